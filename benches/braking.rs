//! Criterion benchmarks of the simulator core.
//!
//! `cargo bench -p siwms-core --bench braking` (full) or with `-- --quick` for a fast pass.
//! Report ratios, not absolute times: simulated seconds per wall second, adaptive vs fixed
//! step at equal accuracy, cost vs N_tr and vs duration.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use siwms_core::integrate::OdeSystem;
use siwms_core::params::{MotorMode, RoadClass, SolverMethod};
use siwms_core::road::{IsoClass, Surface};
use siwms_core::vehicle::{Phase, Plant, PlantSystem, N};
use siwms_core::{build_road, simulate, Config};

fn iso_b_cobble(motor: MotorMode) -> Config {
    let mut c = Config::default();
    c.scenario.road_class = RoadClass::Iso(IsoClass::B);
    c.scenario.surface = Surface::Cobblestone;
    c.scenario.motor = motor;
    c
}

/// One right-hand-side evaluation on a rough road, vs the number of radial elements.
fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    for n_tr in [5.0, 10.0, 20.0, 40.0] {
        let mut cfg = iso_b_cobble(MotorMode::Unpowered);
        cfg.tire.n_tr = n_tr;
        let road = build_road(&cfg).unwrap();
        let plant = Plant::new(&cfg, &road).unwrap();
        let y = plant.initial_condition(cfg.scenario.v0_mps()).y0;
        let mut sys = PlantSystem::new(&plant, Phase::Braking, &y);
        let mut dy = [0.0; N];
        g.bench_with_input(BenchmarkId::new("n_tr", n_tr as usize), &n_tr, |b, _| {
            b.iter(|| {
                sys.rhs(0.0, black_box(&y), &mut dy);
                black_box(dy[0])
            })
        });
    }
    g.finish();
}

/// One powered right-hand-side evaluation in braking with all four phases carrying current
/// (the chopping state), and with all phases idle (i = U = 0: the pre-roll).
fn rhs_powered(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs_powered");
    let cfg = iso_b_cobble(MotorMode::Powered);
    let road = build_road(&cfg).unwrap();
    let plant = Plant::new(&cfg, &road).unwrap();
    let y0 = plant.initial_condition(cfg.scenario.v0_mps()).y0;
    let mut dy = [0.0; N];
    for (name, current, volts) in [("idle", 0.0, 0.0), ("chopping", 40.0, 300.0)] {
        let mut y = y0;
        for k in 0..4 {
            y[siwms_core::vehicle::idx::I1 + k] = current;
        }
        let u = [volts, -volts, volts, -volts];
        g.bench_function(name, |b| {
            b.iter(|| {
                let s = plant.evaluate_with(Phase::Braking, 0.0, black_box(&y), &u, &mut dy);
                black_box((dy[0], s.f_uz))
            })
        });
    }
    g.finish();
}

/// Whole ISO-B cobblestone braking runs (≈ 4.95 simulated seconds with the pre-roll).
fn braking(c: &mut Criterion) {
    let mut g = c.benchmark_group("braking_iso_b_cobble");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let cases: [(&str, MotorMode, SolverMethod, f64, f64); 8] = [
        (
            "unpowered_rk4_dt1e-5",
            MotorMode::Unpowered,
            SolverMethod::Rk4,
            1e-5,
            0.0,
        ),
        (
            "unpowered_rk4_dt5e-4",
            MotorMode::Unpowered,
            SolverMethod::Rk4,
            5e-4,
            0.0,
        ),
        (
            "unpowered_dopri5_rtol1e-4",
            MotorMode::Unpowered,
            SolverMethod::Dopri5,
            0.0,
            1e-4,
        ),
        (
            "unpowered_dopri5_rtol1e-6",
            MotorMode::Unpowered,
            SolverMethod::Dopri5,
            0.0,
            1e-6,
        ),
        (
            "powered_rk4_dt1e-5",
            MotorMode::Powered,
            SolverMethod::Rk4,
            1e-5,
            0.0,
        ),
        // The pre-roll at the braking step (solver.dt_pre = dt): the behaviour before dt_pre.
        (
            "powered_rk4_dt1e-5_pre1e-5",
            MotorMode::Powered,
            SolverMethod::Rk4,
            1e-5,
            -1.0,
        ),
        (
            "powered_rk4_dt2e-5",
            MotorMode::Powered,
            SolverMethod::Rk4,
            2e-5,
            0.0,
        ),
        (
            "powered_rk4_dt5e-5",
            MotorMode::Powered,
            SolverMethod::Rk4,
            5e-5,
            0.0,
        ),
    ];
    for (name, motor, method, dt, rtol) in cases {
        let mut cfg = iso_b_cobble(motor);
        cfg.solver.method = method;
        if dt > 0.0 {
            cfg.solver.dt = dt;
        }
        if rtol < 0.0 {
            cfg.solver.dt_pre = cfg.solver.dt;
        }
        if rtol > 0.0 {
            cfg.solver.rtol = rtol;
            cfg.solver.atol = rtol * 1e-3;
        }
        let road = build_road(&cfg).unwrap();
        let sim_secs = simulate(&cfg, &road).unwrap().metrics.t_cut + cfg.scenario.t_pre;
        eprintln!("{name}: {sim_secs:.3} simulated seconds per run");
        g.bench_function(name, |b| {
            b.iter(|| black_box(simulate(&cfg, &road).unwrap().metrics.rva))
        });
    }
    g.finish();
}

/// Cost vs duration: constant-speed pre-roll of 0.5, 1, 2 and 4 s (brakes off).
fn duration(c: &mut Criterion) {
    let mut g = c.benchmark_group("duration");
    g.sample_size(10);
    let mut cfg = iso_b_cobble(MotorMode::Unpowered);
    cfg.solver.dt = 1e-4;
    let road = build_road(&cfg).unwrap();
    let plant = Plant::new(&cfg, &road).unwrap();
    let ic = plant.initial_condition(cfg.scenario.v0_mps());
    for secs in [0.5, 1.0, 2.0, 4.0] {
        g.throughput(Throughput::Elements((secs * 1e4) as u64));
        g.bench_with_input(BenchmarkId::new("seconds", secs), &secs, |b, &secs| {
            b.iter(|| {
                let mut sys = PlantSystem::new(
                    &plant,
                    Phase::PreRoll {
                        t_drive: ic.t_drive,
                    },
                    &ic.y0,
                );
                let out = siwms_core::integrate::integrate(
                    &cfg.solver.method(),
                    &mut sys,
                    0.0,
                    &ic.y0,
                    secs,
                    siwms_core::integrate::no_event(),
                    &mut |_s: &siwms_core::integrate::StepView<'_, N>| {
                        core::ops::ControlFlow::Continue(())
                    },
                )
                .unwrap();
                black_box(out.y[0])
            })
        });
    }
    g.finish();
}

/// Cost of the isolated-signal strength of a generated case (`diagnose::truth`): the smoke
/// test's case (params/diagnose/null_small.toml: two ISO-B stops and a class-C cruise) with a
/// 20 ms brake lag, generated without and with its effect-free twins (windowed on the stops,
/// whole-run on the cruise). The module claims about one more pass of the runs; the ratio of
/// the two is the measure.
fn case_generation(c: &mut Criterion) {
    use siwms_core::diagnose::truth::{generate_with, GenConfig};
    let text = include_str!("../params/diagnose/null_small.toml").replacen(
        "[effects]\n",
        "[effects]\nbrake_lag = { tau_s = 0.02 }\n",
        1,
    );
    assert!(
        text.contains("brake_lag"),
        "null_small.toml lost its [effects] table"
    );
    let gen = GenConfig::from_toml_str(&text).unwrap();
    let mut g = c.benchmark_group("case_generation");
    g.sample_size(10);
    for (name, strength) in [("plain", false), ("with_strength", true)] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(generate_with(&gen, strength).unwrap().strength))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    rhs,
    rhs_powered,
    braking,
    duration,
    case_generation
);
criterion_main!(benches);
