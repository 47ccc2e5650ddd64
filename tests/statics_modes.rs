//! Static equilibrium and linear modes of the NTDC model (spec §5.2, §5.3).

mod common;

use common::*;
use nalgebra::DMatrix;
use siwms_core::params::{Config, ElementAngles, RoadClass};
use siwms_core::road::Surface;
use siwms_core::vehicle::{idx, Phase, Plant, N};

fn plant_at(cfg: &Config, road: &siwms_core::road::RoadProfile) -> Plant<'static> {
    // Leak the road for the 'static lifetime: tests only.
    let road: &'static _ = Box::leak(Box::new(road.clone()));
    Plant::new(cfg, road).unwrap()
}

#[test]
fn static_equilibrium_forces_and_accelerations() {
    for v0_kmh in [0.0_f64, 60.0] {
        let mut cfg = config(RoadClass::Flat, Surface::DryAsphalt);
        if v0_kmh > 0.0 {
            cfg.scenario.v0_kmh = v0_kmh;
        }
        let plant = plant_at(&cfg, &flat());
        let ic = plant.initial_condition(v0_kmh / 3.6);
        let mut dy = [0.0; N];
        let s = plant.evaluate(
            Phase::PreRoll {
                t_drive: ic.t_drive,
            },
            0.0,
            &ic.y0,
            &mut dy,
        );
        let w = plant.w_static;
        assert!((w - 3631.17).abs() < 0.01, "W = {w}");
        assert!((s.f_cz - w).abs() < 1e-6, "F_cZ = {}", s.f_cz);
        assert!((s.f_tz - 3570.84).abs() < 0.01, "F_tz = {}", s.f_tz);
        assert!((s.f_bv - 3350.1).abs() < 0.1, "F_bv = {}", s.f_bv);
        assert!((s.f_sus - 3256.9).abs() < 0.1, "F_sus = {}", s.f_sus);
        for r in AZ {
            assert!(
                dy[r].abs() <= 1e-9,
                "vertical acceleration {} = {:e} at {v0_kmh} km/h",
                r,
                dy[r]
            );
        }
        // Bearing sag and suspension deflection (spec §5.2.4).
        let sag = ic.y0[idx::Z_MR] - ic.y0[idx::Z_MS];
        assert!((sag - 161.1e-6).abs() < 0.1e-6, "sag {sag}");
        let defl = ic.y0[idx::Z_MS] - ic.y0[idx::Z_S];
        assert!((defl - 101.8e-3).abs() < 0.05e-3, "suspension {defl}");
        // Flat road: no longitudinal element force with symmetric angles (spec §5.2.7).
        assert!(s.f_tx.abs() < 1e-9 * s.f_tz, "F_tx = {:e}", s.f_tx);
        if v0_kmh > 0.0 {
            assert!((ic.omega0 - 53.230).abs() < 1e-3, "ω0 = {}", ic.omega0);
            assert!(
                (ic.rho_r0 - 14.061e-3).abs() < 2e-6,
                "ρ_r(ω0) = {}",
                ic.rho_r0
            );
            assert!((ic.r_e0 - 0.31310).abs() < 1e-5, "r_e0 = {}", ic.r_e0);
            // Free rolling at the initial condition: λ_d = 0 by construction.
            assert!(s.e_slip.abs() < 0.02);
        }
    }
}

#[test]
fn paper_asymmetric_angles_create_a_spurious_longitudinal_force() {
    let mut cfg = config(RoadClass::Flat, Surface::DryAsphalt);
    cfg.model.element_angles = ElementAngles::PaperAsymmetric;
    let plant = plant_at(&cfg, &flat());
    let ic = plant.initial_condition(cfg.scenario.v0_mps());
    let mut dy = [0.0; N];
    let s = plant.evaluate(Phase::Braking, 0.0, &ic.y0, &mut dy);
    assert!(
        s.f_tx.abs() > 10.0,
        "F_tx = {} N should be clearly non-zero",
        s.f_tx
    );
}

/// Undamped natural frequencies (Hz) from K = −M·J over the given coordinates.
fn frequencies(plant: &Plant<'_>, y: &[f64; N], pos: &[usize], masses: &[f64], h: f64) -> Vec<f64> {
    let rows: Vec<usize> = pos.iter().map(|p| p + idx::VEL).collect();
    let j = jacobian(plant, Phase::Braking, y, &rows, pos, h);
    let n = pos.len();
    // Mass-normalised stiffness M^{-1/2} K M^{-1/2} = −M^{1/2} J M^{-1/2}.
    let a = DMatrix::from_fn(n, n, |r, c| -masses[r].sqrt() * j[r][c] / masses[c].sqrt());
    let asym = (&a - a.transpose()).norm() / a.norm();
    assert!(asym < 1e-6, "linearised stiffness not symmetric: {asym:e}");
    let sym = (&a + a.transpose()) * 0.5;
    let mut f: Vec<f64> = sym
        .symmetric_eigenvalues()
        .iter()
        .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

#[test]
fn vertical_modes_match_spec() {
    for (v0_kmh, want) in [
        (0.0_f64, [1.481, 15.00, 99.98, 282.2]),
        (60.0, [1.483, 15.20, 100.19, 282.2]),
    ] {
        // The linearisation point is the static state at v0 (ω0 sets the residual stiffness).
        let cfg = config(RoadClass::Flat, Surface::DryAsphalt);
        let plant = plant_at(&cfg, &flat());
        let ic = plant.initial_condition(v0_kmh / 3.6);
        let v = &plant.vehicle;
        let f = frequencies(&plant, &ic.y0, &Z, &[v.m_t, v.m_mr, v.m_ms, v.m_s], 1e-7);
        for (got, w) in f.iter().zip(want) {
            assert!(
                (got / w - 1.0).abs() < 0.01,
                "{v0_kmh} km/h: {got:.3} Hz vs {w} Hz (all: {f:?})"
            );
        }
    }
}

#[test]
fn longitudinal_and_torsional_modes_match_spec() {
    let cfg = config(RoadClass::Flat, Surface::DryAsphalt);
    let plant = plant_at(&cfg, &flat());
    let ic = plant.initial_condition(0.0);
    let v = &plant.vehicle;
    let x = [idx::X_T, idx::X_MR, idx::X_MS, idx::X_S];
    let f = frequencies(&plant, &ic.y0, &x, &[v.m_t, v.m_mr, v.m_ms, v.m_s], 1e-7);
    assert!(f[0] < 1e-3, "free-free rigid-body mode {}", f[0]);
    for (got, w) in f[1..].iter().zip([4.30, 93.6, 282.1]) {
        assert!(
            (got / w - 1.0).abs() < 0.01,
            "longitudinal {got:.3} Hz vs {w} Hz (all {f:?})"
        );
    }
    let th = [idx::TH_T, idx::TH_MR];
    let f = frequencies(&plant, &ic.y0, &th, &[plant.tire.i_t, v.i_mr], 1e-7);
    assert!(f[0] < 1e-3);
    assert!((f[1] / 73.9 - 1.0).abs() < 0.01, "wind-up {:.3} Hz", f[1]);
}

#[test]
fn vertical_modal_damping_from_eigenvalues() {
    // Spec §5.3: body 0.238 and ring radial 0.084 from the eigenvalues of the linear model.
    let cfg = config(RoadClass::Flat, Surface::DryAsphalt);
    let plant = plant_at(&cfg, &flat());
    let ic = plant.initial_condition(0.0);
    let cols: Vec<usize> = Z
        .iter()
        .copied()
        .chain(Z.iter().map(|z| z + idx::VEL))
        .collect();
    let j = jacobian(
        &plant,
        Phase::PreRoll { t_drive: 0.0 },
        &ic.y0,
        &AZ,
        &cols,
        1e-7,
    );
    let a = DMatrix::from_fn(8, 8, |r, c| {
        if r < 4 {
            if c == r + 4 {
                1.0
            } else {
                0.0
            }
        } else {
            j[r - 4][c]
        }
    });
    let ev = a.complex_eigenvalues();
    let mut modes: Vec<(f64, f64)> = ev
        .iter()
        .filter(|l| l.im > 0.0)
        .map(|l| {
            let wn = l.norm();
            (wn / (2.0 * std::f64::consts::PI), -l.re / wn)
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(modes.len(), 4, "{modes:?}");
    assert!(
        (modes[0].1 - 0.238).abs() < 0.005,
        "body ζ = {}",
        modes[0].1
    );
    assert!(
        (modes[2].1 - 0.084).abs() < 0.005,
        "ring ζ = {}",
        modes[2].1
    );
}

/// `road_follows_body`: the contact (and every tyre element) meets the road at the body's
/// position, shifted by the body's lead over the ring; with the ring and body together the two
/// lookups agree to the last bit.
#[test]
fn a_road_that_follows_the_body_is_met_at_the_body_position() {
    let cfg = config(RoadClass::Flat, Surface::DryAsphalt);
    // A ramp of 1 % with a 2 mm step at 1 m: distinct heights everywhere.
    let xs: Vec<f64> = (0..=400).map(|i| -1.0 + 0.01 * i as f64).collect();
    let zs: Vec<f64> = xs
        .iter()
        .map(|&x| 0.01 * x + if x > 1.0 { 0.002 } else { 0.0 })
        .collect();
    let road = siwms_core::road::RoadProfile::from_points(&xs, &zs, 0.005).unwrap();
    let mut plant = plant_at(&cfg, &road);
    let ic = plant.initial_condition(10.0);
    let ph = Phase::PreRoll {
        t_drive: ic.t_drive,
    };
    let mut dy = [0.0; N];
    let mut y = ic.y0;
    for x in &mut y[idx::X_T..=idx::X_S] {
        *x += 1.05;
    }
    let ring = plant.evaluate(ph, 0.0, &y, &mut dy);
    plant.road_follows_body = true;
    let body = plant.evaluate(ph, 0.0, &y, &mut dy);
    assert_eq!(ring, body, "ring and body at the same position");
    // The ring 0.15 m behind the body (braking): the body meets the road past the step.
    for x in &mut y[idx::X_T..=idx::X_MS] {
        *x -= 0.15;
    }
    let s = plant.evaluate(ph, 0.0, &y, &mut dy);
    let expect = road.height(y[idx::X_S]);
    assert!(
        (s.q_cp - expect).abs() < 1e-12,
        "q_cp {} against {expect}",
        s.q_cp
    );
    plant.road_follows_body = false;
    let s = plant.evaluate(ph, 0.0, &y, &mut dy);
    assert!((s.q_cp - road.height(y[idx::X_T])).abs() < 1e-12);
    assert!(
        (expect - s.q_cp - 0.002 - 0.0015).abs() < 1e-9,
        "the step and the ramp"
    );
}
