//! Criterion benchmarks of the active-set projection (`safety::active_set::project`) for
//! m = 1..32 rows, D = 2 and 3: r feasible (one scan), r outside (rows active at the answer),
//! rows with no common point (least-violation phases), and at m = 32 the degenerate worst
//! case of all rows tight at the least violation; clarabel for reference.

// criterion_main! generates the undocumented `main` of this bench binary.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::SVector;
use safehri::safety::active_set::project;
use safehri::safety::index::Halfspace;
use safehri::safety::qp::{project_general, QpSettings};
use std::time::Duration;

/// Deterministic unit normals spread over the circle (D = 2) or the sphere (D = 3).
fn normal<const D: usize>(k: usize, m: usize) -> SVector<f64, D> {
    let th = 2.0 * std::f64::consts::PI * (k as f64 + 0.3) / m as f64;
    let z = if D == 3 {
        (k as f64 * 0.618).fract() * 1.6 - 0.8
    } else {
        0.0
    };
    let rho = (1.0 - z * z).sqrt();
    SVector::from_fn(|j, _| [rho * th.cos(), rho * th.sin(), z][j])
}

/// How the rows sit around the origin.
#[derive(Clone, Copy)]
enum Kind {
    /// S > 0: a polytope containing the origin.
    Feasible,
    /// S < 0 of a few sizes: no common point; D + 1 rows tight at the least violation.
    Infeasible,
    /// S = -0.5 |L| for all: every row tight at the least violation (a worst case for the
    /// LP's pivoting; physical constraints do not coincide like this).
    AllTight,
}

fn rows<const D: usize>(m: usize, kind: Kind) -> Vec<Halfspace<D>> {
    (0..m)
        .map(|k| {
            let a = normal::<D>(k, m) * (1.0 + 0.5 * (k % 3) as f64);
            let s = match kind {
                Kind::Feasible => 1.0 + 0.25 * (k % 4) as f64,
                Kind::Infeasible => -0.5 + 0.1 * (k % 4) as f64,
                Kind::AllTight => -0.5,
            };
            Halfspace {
                l: a,
                s: s * a.norm(),
            }
        })
        .collect()
}

fn bench<const D: usize>(c: &mut Criterion) {
    let lo = SVector::<f64, D>::repeat(-5.0);
    let hi = SVector::<f64, D>::repeat(5.0);
    let inside = SVector::<f64, D>::from_fn(|j, _| [0.1, -0.2, 0.1][j]);
    let mut g = c.benchmark_group(format!("active_set/D={D}"));
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(40);
    for m in [1, 2, 4, 8, 16, 32] {
        let feasible_rows = rows::<D>(m, Kind::Feasible);
        // Beyond the first rows: one to D of them active at the answer.
        let outside = (normal::<D>(0, m) + normal::<D>(1, m) * 0.5) * 3.0;
        let p = project(&inside, &feasible_rows, &lo, &hi).unwrap();
        assert!(p.feasible && p.u == inside, "feasible case");
        g.bench_with_input(BenchmarkId::new("r feasible", m), &m, |b, _| {
            b.iter(|| project(black_box(&inside), black_box(&feasible_rows), &lo, &hi))
        });
        let p = project(&outside, &feasible_rows, &lo, &hi).unwrap();
        assert!(p.feasible && p.u != outside, "active case");
        g.bench_with_input(BenchmarkId::new("rows active", m), &m, |b, _| {
            b.iter(|| project(black_box(&outside), black_box(&feasible_rows), &lo, &hi))
        });
        let kinds = [
            (Kind::Infeasible, "infeasible"),
            (Kind::AllTight, "all rows tight"),
        ];
        for (kind, name) in kinds {
            if m <= D || matches!(kind, Kind::AllTight) && m != 32 {
                continue;
            }
            let bad = rows::<D>(m, kind);
            assert!(
                !project(&outside, &bad, &lo, &hi).unwrap().feasible,
                "{name}"
            );
            g.bench_with_input(BenchmarkId::new(name, m), &m, |b, _| {
                b.iter(|| project(black_box(&outside), black_box(&bad), &lo, &hi))
            });
        }
    }
    g.finish();
}

fn clarabel(c: &mut Criterion) {
    let lo = SVector::<f64, 2>::repeat(-5.0);
    let hi = SVector::<f64, 2>::repeat(5.0);
    let outside = (normal::<2>(0, 4) + normal::<2>(1, 4) * 0.5) * 3.0;
    let settings = QpSettings::default();
    let mut g = c.benchmark_group("clarabel/D=2");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(20);
    for m in [4, 32] {
        let r: Vec<_> = rows::<2>(m, Kind::Feasible)
            .iter()
            .map(|h| (h.l, h.s))
            .collect();
        g.bench_with_input(BenchmarkId::new("rows active", m), &m, |b, _| {
            b.iter(|| project_general(black_box(&outside), black_box(&r), &lo, &hi, &settings))
        });
    }
    g.finish();
}

criterion_group!(benches, bench::<2>, bench::<3>, clarabel);
criterion_main!(benches);
