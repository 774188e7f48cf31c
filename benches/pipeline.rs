//! Criterion benchmarks of the pieces of one step: the estimator update, the exploration
//! objective, the safety monitor (closed form and clarabel), and whole agent steps.

// criterion_main! generates the undocumented `main` of this bench binary.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix4, Vector2, Vector4};
use safehri::agent::{HumanObservation, Observation, PlanarAgent};
use safehri::config::{Config, CovNorm, HumanParams, Strategy};
use safehri::dynamics::DoubleIntegrator;
use safehri::estimate::HumanModel;
use safehri::safety::index::IndexParams;
use safehri::safety::monitor::{HumanBelief, SafetyMonitor};
use safehri::safety::qp::{project_general, project_halfspace_box, QpSettings};

fn estimator(c: &mut Criterion) {
    let cfg = Config::default();
    let mut model =
        HumanModel::<2, 4, 8>::new(&cfg.estimator, &HumanParams::default(), 0.1).unwrap();
    let xh = Vector4::new(1.0, 0.5, 0.2, -0.1);
    let xr = Vector4::new(3.0, 1.0, -0.5, 0.0);
    let g = Vector2::new(-4.0, 2.0);
    let phi = model.regressor(&xh, &xr, &g);
    let next = xh + Vector4::new(0.02, -0.01, 0.1, 0.05);
    c.bench_function(
        "estimator/update (RLS-PA + Sigma_theta, 32 parameters)",
        |b| b.iter(|| black_box(model.update(black_box(&phi), &xh, &next))),
    );
    let cov = model.covariance_after(&phi);
    c.bench_function("estimator/J(u) one candidate, Frobenius", |b| {
        b.iter(|| black_box(cov.norm_after(black_box(&phi), &model.params, CovNorm::Frobenius)))
    });
    c.bench_function("estimator/J(u) one candidate, trace", |b| {
        b.iter(|| black_box(cov.norm_after(black_box(&phi), &model.params, CovNorm::Trace)))
    });
}

fn monitor(c: &mut Criterion) {
    let m = SafetyMonitor::<2, 4> {
        params: IndexParams {
            d_min: 2.0,
            eta: 1.0,
            lambda0: 1.0,
            k_phi: 3.0,
            sigma_bound: 3.0,
            dt: 0.1,
            discrete_guard: true,
        },
        enabled: true,
        robot: DoubleIntegrator::new(0.1),
        u_max: 10.0,
        v_max: 2.0,
        backstop: None,
        fallback: safehri::config::Fallback::MaxMinMargin,
    };
    let xr = Vector4::new(2.5, 0.0, -1.5, 0.3);
    let h = HumanBelief {
        state: Vector4::zeros(),
        predicted: Vector4::new(0.0, 0.0, 0.1, 0.0),
        covariance: Matrix4::identity() * 1e-3,
        residual: Matrix4::zeros(),
        w: 1e-4,
    };
    let (e, hs) = m.assess(&xr, &h);
    let mut evals = [e; 2];
    let mut halfspaces = [hs; 2];
    let u_ref = Vector2::new(-5.0, 1.0);
    c.bench_function("monitor/filter one human (index + closed-form QP)", |b| {
        b.iter(|| {
            black_box(m.filter(
                black_box(&u_ref),
                &xr,
                &[h],
                &mut evals[..1],
                &mut halfspaces[..1],
            ))
        })
    });
    let lo = Vector2::new(-10.0, -10.0);
    let hi = Vector2::new(10.0, 10.0);
    c.bench_function("qp/closed form, one halfspace + box", |b| {
        b.iter(|| {
            black_box(project_halfspace_box(
                black_box(&u_ref),
                &hs.l,
                hs.s,
                &lo,
                &hi,
            ))
        })
    });
    let rows = [(hs.l, hs.s), (Vector2::new(0.3, -1.0), -2.0)];
    let settings = QpSettings::default();
    c.bench_function("qp/clarabel, two halfspaces + box", |b| {
        b.iter(|| {
            black_box(project_general(black_box(&u_ref), &rows, &lo, &hi, &settings).unwrap())
        })
    });
    let halfspaces2 = rows.map(|(l, s)| safehri::safety::Halfspace { l, s });
    c.bench_function("qp/active set, two halfspaces + box", |b| {
        b.iter(|| {
            black_box(
                safehri::safety::active_set::project(black_box(&u_ref), &halfspaces2, &lo, &hi)
                    .unwrap(),
            )
        })
    });
}

/// A fixed scene: robot moving, person nearby walking to its goal.
fn bench_observation() -> (Vector4<f64>, Vector2<f64>, [HumanObservation<2, 4>; 1]) {
    let robot = Vector4::new(-4.0, 1.0, 0.8, -0.2);
    let goal = Vector2::new(6.0, -3.0);
    let human = HumanObservation::new(Vector4::new(0.5, 0.0, -0.4, 0.3), Vector2::new(-7.0, 2.0));
    (robot, goal, [human])
}

fn agent(c: &mut Criterion) {
    for (name, st) in [
        ("risk_neutral", Strategy::RiskNeutral),
        ("risk_seeking", Strategy::RiskSeeking),
    ] {
        let mut cfg = Config::default();
        cfg.explore.strategy = st;
        let mut agent = PlanarAgent::new(cfg).unwrap();
        let (robot, goal, humans) = bench_observation();
        let obs = Observation {
            robot,
            robot_goal: goal,
            humans: &humans,
            external_reference: None,
        };
        c.bench_function(&format!("agent/step {name}"), |b| {
            b.iter(|| black_box(agent.step(black_box(&obs)).unwrap()))
        });
    }
}

criterion_group!(benches, estimator, monitor, agent);
criterion_main!(benches);
