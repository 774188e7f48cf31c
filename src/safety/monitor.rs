//! SafetyMonitor: for each human, phi and the 3-sigma robust halfspace (and, with the
//! backstop, the model-free halfspace of `backstop`); then the projection of the reference onto
//! the halfspaces and the control box (the closed form for one halfspace, the exact active-set
//! method of `active_set` for several).

use crate::config::{Config, Fallback};
use crate::dynamics::{control_box, DoubleIntegrator};
use crate::safety::active_set;
use crate::safety::backstop::{self, BackstopParams};
pub use crate::safety::belief::HumanBelief;
use crate::safety::fallback::{self, Conflict};
use crate::safety::index::{
    constraint, evaluate_with_residual, Halfspace, IndexParams, SafetyEval,
};
use crate::safety::qp::project_halfspace_box;
use nalgebra::SVector;

/// What the monitor did this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitorReport<const D: usize> {
    /// The safe control u*.
    pub u: SVector<f64, D>,
    /// Largest phi over the humans.
    pub phi: f64,
    /// Smallest distance to a human.
    pub distance: f64,
    /// lambda_SEA of the human with the largest phi.
    pub lambda_sea: f64,
    /// Index of the human with the largest phi.
    pub critical: usize,
    /// phi >= 0 for some human and the monitor changed the (box-clamped) reference.
    pub intervention: bool,
    /// The constraints and the control box had no common point; u is the fallback of
    /// `safety.fallback` (the least violation for one person).
    pub infeasible: bool,
    /// The active-set solver refused its input; u is the exact projection for the critical
    /// human alone.
    pub solver_fallback: bool,
    /// Largest backstop index phi_B over the humans (m; -inf without the backstop).
    pub backstop_phi: f64,
}

/// The safe set algorithm's monitor.
#[derive(Clone, Debug, PartialEq)]
pub struct SafetyMonitor<const D: usize, const N: usize> {
    /// Index parameters.
    pub params: IndexParams,
    /// Whether the reference is filtered at all.
    pub enabled: bool,
    /// Robot dynamics (for L, S).
    pub robot: DoubleIntegrator<D, N>,
    /// Control bound.
    pub u_max: f64,
    /// Speed limit.
    pub v_max: f64,
    /// The model-free backstop, when on.
    pub backstop: Option<BackstopParams>,
    /// What applies when no control satisfies every constraint of several people.
    pub fallback: Fallback,
}

/// Relative change below which the monitor is said not to have acted.
const ACTED_TOL: f64 = 1e-9;

impl<const D: usize, const N: usize> SafetyMonitor<D, N> {
    /// The monitor `c` configures: its index parameters, the robot's limits and dynamics, the
    /// backstop when on (which assumes people no faster than `human.v_max`).
    pub fn from_config(c: &Config) -> Self {
        SafetyMonitor {
            params: IndexParams {
                d_min: c.safety.d_min,
                eta: c.safety.eta,
                lambda0: c.safety.lambda0,
                k_phi: c.safety.k_phi,
                sigma_bound: c.safety.sigma_bound,
                dt: c.dt,
                discrete_guard: c.safety.discrete_guard,
            },
            enabled: c.safety.enabled,
            robot: DoubleIntegrator::new(c.dt),
            u_max: c.robot.u_max,
            v_max: c.robot.v_max,
            backstop: c.safety.backstop.then_some(BackstopParams {
                d_min: c.safety.d_min,
                v_human: c.human.v_max,
                accel: c.safety.backstop_accel,
                dt: c.dt,
            }),
            fallback: c.safety.fallback,
        }
    }

    /// The control box of this step at robot state `x_r`.
    pub fn control_box(&self, x_r: &SVector<f64, N>) -> (SVector<f64, D>, SVector<f64, D>) {
        control_box::<D, N>(x_r, self.robot.dt, self.u_max, self.v_max)
    }

    /// phi and the halfspace for one human.
    pub fn assess(
        &self,
        x_r: &SVector<f64, N>,
        h: &HumanBelief<N>,
    ) -> (SafetyEval<N>, Halfspace<D>) {
        let e = evaluate_with_residual::<D, N>(
            &self.params,
            x_r,
            &h.state,
            &h.covariance,
            &h.residual,
            h.w,
        );
        let c = constraint(&self.params, &e, &self.robot, x_r, &h.state, &h.predicted);
        (e, c)
    }

    /// Halfspaces per human: 2 with the backstop, 1 without.
    pub fn rows_per_human(&self) -> usize {
        if self.backstop.is_some() {
            2
        } else {
            1
        }
    }

    /// Filters `u_ref` at robot state `x_r` against every human (none: the clamped reference,
    /// phi = -inf, distance = +inf); writes each human's
    /// evaluation into `evals` (same length as `humans`) and the halfspaces into `halfspaces`
    /// (`rows_per_human()` per human: the model's for human k at k, the backstop's at n + k).
    /// Allocation-free.
    pub fn filter(
        &self,
        u_ref: &SVector<f64, D>,
        x_r: &SVector<f64, N>,
        humans: &[HumanBelief<N>],
        evals: &mut [SafetyEval<N>],
        halfspaces: &mut [Halfspace<D>],
    ) -> MonitorReport<D> {
        let n = humans.len();
        let (lo, hi) = self.control_box(x_r);
        let clamped = SVector::<f64, D>::from_fn(|i, _| u_ref[i].clamp(lo[i], hi[i]));
        let mut critical = 0;
        let mut backstop_phi = f64::NEG_INFINITY;
        for (k, h) in humans.iter().enumerate() {
            let (e, c) = self.assess(x_r, h);
            evals[k] = e;
            halfspaces[k] = c;
            if e.phi > evals[critical].phi {
                critical = k;
            }
            if let Some(bp) = &self.backstop {
                let b = backstop::evaluate::<D, N>(bp, x_r, &h.state);
                backstop_phi = backstop_phi.max(b.phi);
                halfspaces[n + k] = backstop::constraint(bp, &b, &self.robot, x_r);
            }
        }
        let rows = &halfspaces[..n * self.rows_per_human()];
        let distance = evals[..n].iter().map(|e| e.d).fold(f64::INFINITY, f64::min);
        // Nobody to guard: phi = -inf and lambda_SEA = 0, the values of a person infinitely far.
        let (phi, lambda_sea) = evals[..n]
            .get(critical)
            .map_or((f64::NEG_INFINITY, 0.0), |e| (e.phi, e.lambda_sea));
        let mut report = MonitorReport {
            u: clamped,
            phi,
            distance,
            lambda_sea,
            critical,
            intervention: false,
            infeasible: false,
            solver_fallback: false,
            backstop_phi,
        };
        let violated = |c: &Halfspace<D>| c.s.is_finite() && c.l.dot(&clamped) > c.s;
        if !self.enabled || !rows.iter().any(violated) {
            return report;
        }
        // One finite row: the closed form; several: the exact active-set method (clarabel is
        // its cross-check in the tests). Both allocation-free.
        let mut finite = rows.iter().filter(|c| c.s.is_finite());
        let projection = match (finite.next(), finite.next()) {
            (Some(c), None) => project_halfspace_box(&clamped, &c.l, c.s, &lo, &hi),
            _ => match active_set::project(&clamped, rows, &lo, &hi) {
                Ok(p) => p,
                Err(_) => {
                    // Unreachable for validated inputs (finite, at most 2 MAX_HUMANS rows).
                    report.solver_fallback = true;
                    let c = &halfspaces[critical];
                    project_halfspace_box(&clamped, &c.l, c.s, &lo, &hi)
                }
            },
        };
        // Several people whose rows conflict: the fallback design decides who is defended.
        let projection =
            if !projection.feasible && n >= 2 && self.fallback != Fallback::LeastViolation {
                let conflict = Conflict {
                    clamped,
                    lo,
                    hi,
                    x_r: *x_r,
                    humans,
                    evals: &evals[..n],
                    rows,
                    per_person: self.rows_per_human(),
                    d_min: self.params.d_min,
                    v_max: self.v_max,
                };
                fallback::apply(self.fallback, &conflict)
            } else {
                projection
            };
        report.u = projection.u;
        report.infeasible = !projection.feasible;
        let scale = 1.0 + clamped.norm();
        report.intervention = (projection.u - clamped).norm() > ACTED_TOL * scale;
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::index::evaluate;
    use nalgebra::{Matrix4, Vector2, Vector4};

    fn monitor() -> SafetyMonitor<2, 4> {
        SafetyMonitor {
            params: crate::safety::index::tests::params(),
            enabled: true,
            robot: DoubleIntegrator::new(0.1),
            u_max: 10.0,
            v_max: 5.0,
            backstop: None,
            fallback: Fallback::LeastViolation,
        }
    }

    fn belief(x: Vector4<f64>) -> HumanBelief<4> {
        HumanBelief {
            state: x,
            predicted: x,
            covariance: Matrix4::zeros(),
            residual: Matrix4::zeros(),
            w: 0.0,
        }
    }

    #[test]
    fn far_away_the_reference_passes_unchanged() {
        let m = monitor();
        let mut ev = [evaluate::<2, 4>(
            &m.params,
            &Vector4::zeros(),
            &Vector4::zeros(),
            &Matrix4::zeros(),
        ); 1];
        let mut hs = [Halfspace {
            l: Vector2::zeros(),
            s: 0.0,
        }; 1];
        let r = m.filter(
            &Vector2::new(3.0, -1.0),
            &Vector4::new(10.0, 0.0, 0.0, 0.0),
            &[belief(Vector4::zeros())],
            &mut ev,
            &mut hs,
        );
        assert_eq!(r.u, Vector2::new(3.0, -1.0));
        assert!(!r.intervention && !r.infeasible && !r.solver_fallback && r.phi < 0.0);
        // phi < 0 without the guard: no constraint at all (S = +inf), nothing to solve.
        assert_eq!(hs[0].s, f64::INFINITY);
    }

    #[test]
    fn closing_in_the_robot_brakes_and_the_step_satisfies_the_constraint() {
        let m = monitor();
        let xr = Vector4::new(2.0, 0.0, -2.0, 0.0);
        let mut ev = [evaluate::<2, 4>(&m.params, &xr, &Vector4::zeros(), &Matrix4::zeros()); 2];
        let mut hs = [Halfspace {
            l: Vector2::zeros(),
            s: 0.0,
        }; 2];
        let r = m.filter(
            &Vector2::new(-5.0, 0.0),
            &xr,
            &[belief(Vector4::zeros())],
            &mut ev,
            &mut hs,
        );
        assert!(r.intervention && !r.infeasible);
        // From the hand numbers in index.rs: -2.2 u_x <= -10, so u_x >= 4.545...
        assert!((r.u[0] - 10.0 / 2.2).abs() < 1e-9, "{}", r.u);
        // Two humans, the second far away: clarabel path, same answer.
        let far = belief(Vector4::new(-20.0, 5.0, 0.0, 0.0));
        let r2 = m.filter(
            &Vector2::new(-5.0, 0.0),
            &xr,
            &[belief(Vector4::zeros()), far],
            &mut ev,
            &mut hs,
        );
        assert!((r2.u - r.u).norm() < 1e-6 && r2.intervention && r2.critical == 0);
        // Two people at the same place tie in phi: the first is the critical one.
        let same = belief(Vector4::zeros());
        let r3 = m.filter(
            &Vector2::new(-5.0, 0.0),
            &xr,
            &[same, same],
            &mut ev,
            &mut hs,
        );
        assert_eq!(r3.critical, 0);
        assert!((r3.u - r.u).norm() < 1e-6);
        // The nearer person is critical wherever it is in the list.
        let r4 = m.filter(
            &Vector2::new(-5.0, 0.0),
            &xr,
            &[far, belief(Vector4::zeros())],
            &mut ev,
            &mut hs,
        );
        assert_eq!(r4.critical, 1);
        assert_eq!((r4.phi, r4.lambda_sea), (ev[1].phi, ev[1].lambda_sea));
    }

    /// A small correction is an intervention, a reference already inside is not: from the hand
    /// numbers (u_x >= 10 / 2.2 = 4.545...), u_ref = (4, 1) moves by 0.545 to (4.545, 1), and
    /// u_ref = (5, 1) passes unchanged.
    #[test]
    fn a_small_correction_counts_as_an_intervention() {
        let m = monitor();
        let xr = Vector4::new(2.0, 0.0, -2.0, 0.0);
        let mut ev = [evaluate::<2, 4>(&m.params, &xr, &Vector4::zeros(), &Matrix4::zeros()); 1];
        let mut hs = [Halfspace {
            l: Vector2::zeros(),
            s: 0.0,
        }; 1];
        let humans = [belief(Vector4::zeros())];
        let r = m.filter(&Vector2::new(4.0, 1.0), &xr, &humans, &mut ev, &mut hs);
        assert!(
            (r.u - Vector2::new(10.0 / 2.2, 1.0)).norm() < 1e-9,
            "{}",
            r.u
        );
        assert!(r.intervention && !r.infeasible && r.phi > 0.0);
        assert!((r.phi - 4.2).abs() < 1e-12 && r.distance == 2.0 && r.critical == 0);
        assert_eq!(r.lambda_sea, 1.0);
        let r = m.filter(&Vector2::new(5.0, 1.0), &xr, &humans, &mut ev, &mut hs);
        assert_eq!(r.u, Vector2::new(5.0, 1.0));
        assert!(!r.intervention && !r.infeasible);
        // A change below the tolerance ACTED_TOL (1 + |u_ref|) (here 1e-9 x 5.6) is rounding,
        // not an intervention; one of 3 times that is.
        let edge = 10.0 / 2.2;
        let r = m.filter(
            &Vector2::new(edge - 4e-9, 1.0),
            &xr,
            &humans,
            &mut ev,
            &mut hs,
        );
        assert!((r.u[0] - edge).abs() < 1e-12 && !r.intervention, "{}", r.u);
        // The tolerance is relative to 1 + |u_ref| (5.65e-9 here), not to |u_ref| (4.65e-9).
        let r = m.filter(
            &Vector2::new(edge - 5.1e-9, 1.0),
            &xr,
            &humans,
            &mut ev,
            &mut hs,
        );
        assert!((r.u[0] - edge).abs() < 1e-12 && !r.intervention, "{}", r.u);
        let r = m.filter(
            &Vector2::new(edge - 1.7e-8, 1.0),
            &xr,
            &humans,
            &mut ev,
            &mut hs,
        );
        assert!((r.u[0] - edge).abs() < 1e-12 && r.intervention, "{}", r.u);
        // Switched off, the monitor reports phi but passes the reference.
        let off = SafetyMonitor {
            enabled: false,
            ..m.clone()
        };
        let r = off.filter(&Vector2::new(4.0, 1.0), &xr, &humans, &mut ev, &mut hs);
        assert_eq!(r.u, Vector2::new(4.0, 1.0));
        assert!(!r.intervention && (r.phi - 4.2).abs() < 1e-12);
    }

    /// With the backstop, each person has two rows: the model's at k and the backstop's at
    /// n + k, each the constraint of its own module for that person; backstop_phi is the
    /// largest phi_B (0.125 by hand for the near person, see backstop.rs).
    #[test]
    fn with_the_backstop_the_rows_are_the_models_then_the_backstops() {
        let bp = BackstopParams {
            d_min: 2.0,
            v_human: 1.5,
            accel: 5.0,
            dt: 0.1,
        };
        let m = SafetyMonitor {
            backstop: Some(bp),
            ..monitor()
        };
        assert_eq!(m.rows_per_human(), 2);
        assert_eq!(monitor().rows_per_human(), 1);
        let xr = Vector4::new(2.5, 0.0, -1.0, 0.0);
        let humans = [
            belief(Vector4::zeros()),
            belief(Vector4::new(-20.0, 5.0, 0.0, 0.0)),
        ];
        let mut ev = [evaluate::<2, 4>(&m.params, &xr, &Vector4::zeros(), &Matrix4::zeros()); 2];
        let mut hs = [Halfspace {
            l: Vector2::zeros(),
            s: 0.0,
        }; 4];
        let r = m.filter(&Vector2::new(-3.0, 0.0), &xr, &humans, &mut ev, &mut hs);
        for (k, h) in humans.iter().enumerate() {
            assert_eq!(hs[k], m.assess(&xr, h).1, "model row {k}");
            let b = backstop::evaluate::<2, 4>(&bp, &xr, &h.state);
            assert_eq!(
                hs[2 + k],
                backstop::constraint(&bp, &b, &m.robot, &xr),
                "backstop row {k}"
            );
        }
        assert!((r.backstop_phi - 0.125).abs() < 1e-12, "{}", r.backstop_phi);
        assert!(r.intervention);
        // Without the backstop the same step reports -inf.
        let r = monitor().filter(
            &Vector2::new(-3.0, 0.0),
            &xr,
            &humans,
            &mut ev,
            &mut hs[..2],
        );
        assert_eq!(r.backstop_phi, f64::NEG_INFINITY);
    }

    #[test]
    fn infeasible_case_brakes_as_hard_as_possible() {
        let m = monitor();
        let xr = Vector4::new(3.0, 0.0, -4.0, 0.0);
        let mut ev = [evaluate::<2, 4>(&m.params, &xr, &Vector4::zeros(), &Matrix4::zeros()); 1];
        let mut hs = [Halfspace {
            l: Vector2::zeros(),
            s: 0.0,
        }; 1];
        let r = m.filter(
            &Vector2::new(-5.0, 2.0),
            &xr,
            &[belief(Vector4::zeros())],
            &mut ev,
            &mut hs,
        );
        assert!(r.infeasible && r.intervention);
        assert_eq!(r.u[0], 10.0);
    }

    /// The field report in miniature: the robot coasts at 0.4 m/s between people on three
    /// sides, slow or standing 2.25 to 2.45 m away, while one walks straight at it at 1 m/s
    /// from 2.07 m. The least violation spends its authority on everyone alike and does not defend
    /// against the walker; imminent-first does (the walker's rows hold), drop-receding at least
    /// moves away from the walker, and max-min margin keeps the most distance from everyone.
    #[test]
    fn the_person_closing_in_is_defended_first() {
        let c = Config::default();
        let robot = Vector4::new(0.0, 0.0, 0.4, 0.0);
        let humans = [
            crate::safety::fallback::tests::belief(Vector4::new(2.07, 0.0, -1.0, 0.0)), // walking at the robot
            crate::safety::fallback::tests::belief(Vector4::new(-2.25, 0.27, 0.0, 0.0)),
            crate::safety::fallback::tests::belief(Vector4::new(0.18, 2.34, 0.1, 0.0)),
            crate::safety::fallback::tests::belief(Vector4::new(0.09, -2.43, 0.0, 0.2)),
        ];
        let n = humans.len();
        let run = |design: Fallback| {
            let mut m = SafetyMonitor::<2, 4>::from_config(&c);
            m.fallback = design;
            let mut evals = [SafetyEval::none(); 4];
            let mut rows = [Halfspace::unconstrained(); 8];
            let r = m.filter(
                &Vector2::new(1.0, 0.0),
                &robot,
                &humans,
                &mut evals,
                &mut rows,
            );
            let walker_held = [rows[0], rows[n]]
                .iter()
                .all(|h| h.l.dot(&r.u) <= h.s + 1e-9 * (1.0 + h.s.abs()));
            (r, walker_held)
        };
        let (least, least_held) = run(Fallback::LeastViolation);
        assert!(least.infeasible, "the scene's constraints conflict");
        assert!(
            !least_held,
            "least violation leaves the walker's rows violated"
        );
        let (first, first_held) = run(Fallback::ImminentFirst);
        assert!(first.infeasible && first_held, "{}", first.u);
        assert!(
            first.u[0] < least.u[0],
            "away from the walker: {} vs {}",
            first.u,
            least.u
        );
        let (drop, _) = run(Fallback::DropReceding);
        assert!(drop.u[0] < least.u[0], "{} vs {}", drop.u, least.u);
        // Max-min margin, recomputed here from its definition: u held for 0.3 s (each axis
        // within the speed limit), then coasting; people on at their predicted and at their
        // observed velocity; the smallest distance over 2 s. Its control has the largest such
        // distance of the 11 x 11 grid and the reference, more than the least violation's and
        // imminent-first's controls.
        let v_max = c.robot.v_max;
        let margin = |u: &Vector2<f64>| {
            let mut p = Vector2::new(robot[0], robot[1]);
            let mut v = Vector2::new(robot[2], robot[3]);
            let mut worst = f64::INFINITY;
            for s in 1..=20 {
                let before = v;
                if s <= 3 {
                    v = (v + 0.1 * u).map(|x| x.clamp(-v_max, v_max));
                }
                p += 0.05 * (before + v);
                let t = s as f64 * 0.1;
                for h in &humans {
                    for vel in [h.predicted.fixed_rows::<2>(2), h.state.fixed_rows::<2>(2)] {
                        let q = h.state.fixed_rows::<2>(0) + t * vel;
                        worst = worst.min((p - q).norm());
                    }
                }
            }
            worst
        };
        let (max_min, _) = run(Fallback::MaxMinMargin);
        assert!(max_min.infeasible);
        let m = SafetyMonitor::<2, 4>::from_config(&c);
        let (lo, hi) = m.control_box(&robot);
        let mut grid_best =
            margin(&Vector2::<f64>::new(1.0, 0.0).zip_zip_map(&lo, &hi, |r, l, h| r.clamp(l, h)));
        for i in 0..11 {
            for j in 0..11 {
                let u = Vector2::new(
                    lo[0] + (hi[0] - lo[0]) * i as f64 / 10.0,
                    lo[1] + (hi[1] - lo[1]) * j as f64 / 10.0,
                );
                grid_best = grid_best.max(margin(&u));
            }
        }
        let got = margin(&max_min.u);
        assert!(
            (got - grid_best).abs() < 1e-9,
            "{got} vs the grid's {grid_best}"
        );
        assert!(got > margin(&least.u) && got > margin(&first.u), "{got}");
        assert!(
            max_min.u[0] < least.u[0],
            "away from the walker: {}",
            max_min.u
        );
    }
}
