//! `Agent::step` allocates nothing with one human, for every strategy and both human models,
//! and neither does the network's run-time path (a counting global allocator watches the
//! calling thread).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::agent::{HumanObservation, Observation, PlanarAgent, SpatialAgent};
use safehri::config::{Config, Strategy, Uncertainty};
use safehri::nn::{input_len, robot_columns, History, Mlp, MlpScratch, LAST_HIDDEN};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn one_human_steps_allocate_nothing() {
    for strategy in [
        Strategy::RiskNeutral,
        Strategy::RiskSeeking,
        Strategy::RiskAverse,
        Strategy::External,
    ] {
        for uncertainty in [Uncertainty::Intrinsic, Uncertainty::Full] {
            let mut c = Config::default();
            c.explore.strategy = strategy;
            c.estimator.uncertainty = uncertainty;
            let mut agent = PlanarAgent::new(c.clone()).unwrap();
            let mut robot = nalgebra::Vector4::new(-3.0, 0.0, 1.0, 0.0);
            let humans = [HumanObservation {
                state: nalgebra::Vector4::new(0.5, 0.2, 0.0, 0.0),
                goal: nalgebra::Vector2::new(4.0, 4.0),
            }];
            let before = allocations();
            for _ in 0..50 {
                let obs = Observation {
                    robot,
                    robot_goal: nalgebra::Vector2::new(5.0, 0.0),
                    humans: &humans,
                    external_reference: Some(nalgebra::Vector2::new(3.0, 0.0)),
                };
                let out = agent.step(&obs).unwrap();
                robot[0] += 0.1 * robot[2];
                robot[2] += 0.1 * out.u[0];
            }
            assert_eq!(allocations() - before, 0, "{strategy:?} {uncertainty:?}");
            let mut spatial_cfg = c.clone();
            spatial_cfg.dim = 3;
            let mut spatial = SpatialAgent::new(spatial_cfg).unwrap();
            let hs = [HumanObservation {
                state: nalgebra::Vector6::new(0.5, 0.2, 0.0, 0.0, 0.0, 0.0),
                goal: nalgebra::Vector3::new(4.0, 4.0, 0.0),
            }];
            let before = allocations();
            for _ in 0..20 {
                let obs = Observation {
                    robot: nalgebra::Vector6::new(-3.0, 0.0, 0.0, 1.0, 0.0, 0.0),
                    robot_goal: nalgebra::Vector3::new(5.0, 0.0, 0.0),
                    humans: &hs,
                    external_reference: Some(nalgebra::Vector3::new(3.0, 0.0, 0.0)),
                };
                spatial.step(&obs).unwrap();
            }
            assert_eq!(
                allocations() - before,
                0,
                "spatial {strategy:?} {uncertainty:?}"
            );
        }
    }
    // The network model: its buffers are allocated when it is built.
    let weights = safehri::estimate::network::default_weights().unwrap();
    for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
        let mut c = Config {
            model: safehri::config::HumanModelKind::Mlp,
            ..Config::default()
        };
        c.explore.strategy = strategy;
        let mut agent = safehri::agent::PlanarMlpAgent::with_network(c, &weights).unwrap();
        let humans = [HumanObservation {
            state: nalgebra::Vector4::new(0.5, 0.2, 0.0, 0.0),
            goal: nalgebra::Vector2::new(4.0, 4.0),
        }];
        let before = allocations();
        for k in 0..30 {
            let obs = Observation {
                robot: nalgebra::Vector4::new(-3.0 + 0.1 * k as f64, 0.0, 1.0, 0.0),
                robot_goal: nalgebra::Vector2::new(5.0, 0.0),
                humans: &humans,
                external_reference: None,
            };
            agent.step(&obs).unwrap();
        }
        assert_eq!(allocations() - before, 0, "network {strategy:?}");
    }
    // The counter works: a Vec allocates.
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before && v.len() == 16);
}

#[test]
fn run_time_network_path_allocates_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let n_in = input_len(2, 3);
    let net = Mlp::he_init(n_in, [64, 64], 4, &mut rng);
    let mut scratch = MlpScratch::new(&net);
    let mut hist = History::new(2, 3);
    let mut input = vec![0.0; n_in];
    let mut out = [0.0; 4];
    let mut varphi = [0.0; LAST_HIDDEN];
    let cols = robot_columns(2, 3);
    let before = allocations();
    let mut acc = 0.0;
    for k in 0..20 {
        let t = k as f64 * 0.1;
        let x_h = [t, -t, 0.5, 0.1];
        let x_r = [3.0 - t, 1.0, -0.4, 0.0];
        let goal = [4.0, 4.0];
        hist.push(&x_h, &x_r, &goal);
        hist.write_input(&mut input);
        net.forward(&input, &mut scratch, &mut out);
        net.last_hidden(&input, &mut scratch, &mut varphi);
        hist.write_input_with_last(&x_h, &x_r, &goal, &mut input);
        net.first_layer_partial(&input, cols.clone(), &mut scratch);
        for c in 0..10 {
            let values = [
                x_r[0] - x_h[0] + c as f64 * 0.01,
                x_r[1] - x_h[1],
                -0.4,
                0.0,
            ];
            net.last_hidden_from_partial(&values, &mut scratch, &mut varphi);
            net.output_from_hidden(&varphi, &mut out);
            acc += out[0];
        }
    }
    let n = allocations() - before;
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations on the run-time network path");
}
