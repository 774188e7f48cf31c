//! What the monitor applies when no control satisfies every constraint: a crowd whose
//! constraints conflict (people on several sides, each of whose backstop assumes a rush at
//! `human.v_max`). The plain least-violation answer (`active_set`, min over the box of the
//! largest violation) spends authority on worst cases about people standing or walking away as
//! much as on the person walking into the robot; these designs defend the people actually
//! closing in first (docs/safety.md, "Crowds", compares them on the crowd suite).
//!
//! - [`Fallback::MaxMinMargin`] (the default): the control, of a grid over the box and the
//!   clamped reference, whose smallest distance to anyone over the next 2 s is largest: u
//!   held for 0.3 s (within the speed limit), then coasting; each person walking on at the
//!   velocity the model predicts and at the one observed, whichever comes closer. It gives up the rows (the step
//!   is infeasible anyway) for what they stand for: distance from the people closing in.
//! - [`Fallback::ImminentFirst`]: order the people by time to collision (the gap to d_min over
//!   the closing speed, the larger of the observed one and the one the model predicts; people
//!   not closing in last, nearest first), keep the longest prefix of that order whose rows can
//!   all hold (by bisection: a prefix's set only shrinks as it grows), satisfy those rows
//!   exactly and the others' rows with the least uniform violation that the prefix allows
//!   (bisection on the shift of their right-hand sides). If even the most imminent person's
//!   own rows conflict, u violates that person's rows least.
//! - [`Fallback::DropReceding`]: drop the backstop rows of the people not closing in (their
//!   worst case is a rush they are not making) and take the least violation of what is left.
//!
//! Only called with two or more people: one person's fallback is the least violation of its
//! own rows, as before. Allocation-free (fixed-size stack buffers of `MAX_ROWS`).

use crate::config::{Fallback, MAX_HUMANS};
use crate::safety::active_set::{self, MAX_ROWS};
use crate::safety::belief::HumanBelief;
use crate::safety::index::{Halfspace, SafetyEval};
use crate::safety::qp::Projection;
use nalgebra::SVector;

/// `MaxMinMargin`: the horizon (s) over which the smallest distance is taken.
const MARGIN_HORIZON_S: f64 = 2.0;
/// `MaxMinMargin`: how long (s) the robot holds a candidate control before coasting.
const MARGIN_HOLD_S: f64 = 0.3;
/// `MaxMinMargin`: the horizon's sampling period (s).
const MARGIN_DT: f64 = 0.1;
/// `MaxMinMargin`: room for the horizon's samples.
const MARGIN_STEPS_MAX: usize = 32;
const _: () = assert!(((MARGIN_HORIZON_S / MARGIN_DT) as usize) < MARGIN_STEPS_MAX);
/// `MaxMinMargin`: grid points per control axis in 2D (121 controls) and in 3D (125): about
/// 2 x 10 x 125 distances per person, some 2 us, inside the budget's cost per person.
const MARGIN_GRID_2D: usize = 11;
/// See `MARGIN_GRID_2D`.
const MARGIN_GRID_3D: usize = 5;

/// Bisection steps on the others' shift: 2^-40 of the initial bracket.
const SHIFT_STEPS: usize = 40;

/// One step whose rows and control box have no common point: what every design reads.
pub struct Conflict<'a, const D: usize, const N: usize> {
    /// The reference clamped into the box [lo, hi].
    pub clamped: SVector<f64, D>,
    /// The control box's lower corner.
    pub lo: SVector<f64, D>,
    /// The control box's upper corner.
    pub hi: SVector<f64, D>,
    /// x_R(k).
    pub x_r: SVector<f64, N>,
    /// The people, n of them.
    pub humans: &'a [HumanBelief<N>],
    /// Their evaluations, as `humans`.
    pub evals: &'a [SafetyEval<N>],
    /// Every row, as `SafetyMonitor::filter` lays them out: person k's model row at k, its
    /// backstop row (if any) at n + k.
    pub rows: &'a [Halfspace<D>],
    /// 1 (model rows) or 2 (and backstop rows).
    pub per_person: usize,
    /// d_min.
    pub d_min: f64,
    /// The robot's speed limit per axis (`robot.v_max`).
    pub v_max: f64,
}

impl<const D: usize, const N: usize> Conflict<'_, D, N> {
    fn people(&self) -> usize {
        self.humans.len()
    }

    fn solve(&self, rows: &[Halfspace<D>]) -> Projection<D> {
        solve(&self.clamped, rows, &self.lo, &self.hi)
    }
}

/// The closing speed of a person (m/s, > 0 when closing in): the larger of the observed one
/// (-d_dot) and the one at the model's predicted velocity.
pub fn closing_speed<const D: usize, const N: usize>(
    x_r: &SVector<f64, N>,
    h: &HumanBelief<N>,
    e: &SafetyEval<N>,
) -> f64 {
    let mut rel_dot_v = 0.0;
    for i in 0..D {
        rel_dot_v += (x_r[i] - h.state[i]) * (x_r[D + i] - h.predicted[D + i]);
    }
    let predicted = if e.d > 0.0 { -rel_dot_v / e.d } else { 0.0 };
    (-e.d_dot).max(predicted)
}

/// (time to collision, distance): the order of urgency, smallest first. Time to collision is
/// max(d - d_min, 0) over the closing speed, +inf for a person not closing in.
pub fn urgency<const D: usize, const N: usize>(
    x_r: &SVector<f64, N>,
    h: &HumanBelief<N>,
    e: &SafetyEval<N>,
    d_min: f64,
) -> (f64, f64) {
    let c = closing_speed::<D, N>(x_r, h, e);
    let gap = (e.d - d_min).max(0.0);
    let ttc = if c > 1e-9 { gap / c } else { f64::INFINITY };
    (ttc, e.d)
}

fn solve<const D: usize>(
    r: &SVector<f64, D>,
    rows: &[Halfspace<D>],
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> Projection<D> {
    // Rows from the monitor are finite and at most MAX_ROWS: an error is unreachable; treat it
    // as "cannot hold" so that the caller keeps a smaller set.
    active_set::project(r, rows, lo, hi).unwrap_or(Projection {
        u: SVector::from_fn(|i, _| r[i].clamp(lo[i], hi[i])),
        feasible: false,
    })
}

/// The fallback control of a step whose rows and box have no common point. Each design keeps
/// its scratch on its own stack (the default needs none).
pub fn apply<const D: usize, const N: usize>(
    design: Fallback,
    c: &Conflict<'_, D, N>,
) -> Projection<D> {
    let n = c.people();
    match design {
        Fallback::LeastViolation => c.solve(&c.rows[..n * c.per_person]),
        Fallback::DropReceding => {
            let mut work = [Halfspace::<D>::unconstrained(); MAX_ROWS];
            let mut m = 0;
            for k in 0..n {
                work[m] = c.rows[k];
                m += 1;
                if c.per_person == 2
                    && closing_speed::<D, N>(&c.x_r, &c.humans[k], &c.evals[k]) > 0.0
                {
                    work[m] = c.rows[n + k];
                    m += 1;
                }
            }
            c.solve(&work[..m])
        }
        Fallback::ImminentFirst => imminent_first(c),
        Fallback::MaxMinMargin => Projection {
            u: max_min_margin(c),
            feasible: false,
        },
    }
}

/// Imminent-first's control.
fn imminent_first<const D: usize, const N: usize>(c: &Conflict<'_, D, N>) -> Projection<D> {
    let n = c.people();
    let mut order = [(0.0f64, 0.0f64, 0usize); MAX_HUMANS];
    for (k, (o, (h, e))) in order
        .iter_mut()
        .zip(c.humans.iter().zip(c.evals))
        .enumerate()
    {
        let (ttc, d) = urgency::<D, N>(&c.x_r, h, e, c.d_min);
        *o = (ttc, d, k);
    }
    let order = &mut order[..n];
    order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // Person j of the order owns work[j * per .. (j + 1) * per].
    let per = c.per_person;
    let mut work = [Halfspace::<D>::unconstrained(); MAX_ROWS];
    for (j, &(_, _, k)) in order.iter().enumerate() {
        work[j * per] = c.rows[k];
        if per == 2 {
            work[j * per + 1] = c.rows[n + k];
        }
    }
    // Longest prefix that can hold: `held` can, `fails` cannot (all n cannot).
    let (mut held, mut fails) = (0, n);
    let mut held_u = c.clamped;
    while fails - held > 1 {
        let mid = (held + fails) / 2;
        let p = c.solve(&work[..mid * per]);
        if p.feasible {
            (held, held_u) = (mid, p.u);
        } else {
            fails = mid;
        }
    }
    if held == 0 {
        // The most imminent person's own rows conflict: violate them least.
        return c.solve(&work[..per]);
    }
    least_violation_of_the_rest(
        &c.clamped,
        &c.lo,
        &c.hi,
        &mut work[..n * per],
        held * per,
        &held_u,
    )
}

/// The control of a grid over the box (and the clamped reference) whose smallest distance to
/// anyone over the next MARGIN_HORIZON_S is largest, the one nearest the reference among ties.
/// The robot holds u for MARGIN_HOLD_S (an escape, not a one-period nudge: held for one period
/// and then coasting, every control looked alike over the horizon and u = 0 often won while
/// two people closed in from opposite sides), each axis within the speed limit, then coasts;
/// each person walks on at the velocity the model predicts and at the one observed, whichever
/// comes closer. People who cannot come closer than the smallest distance found so far (their
/// distance now less what they and the robot can cover in the horizon) are skipped: the same
/// answer, with only the few nearby people evaluated in a large crowd.
fn max_min_margin<const D: usize, const N: usize>(c: &Conflict<'_, D, N>) -> SVector<f64, D> {
    let (clamped, lo, hi, x_r) = (&c.clamped, &c.lo, &c.hi, &c.x_r);
    let dt = MARGIN_DT;
    let steps = (MARGIN_HORIZON_S / dt).round() as usize;
    let hold = (MARGIN_HOLD_S / dt).round() as usize;
    let g = if D == 2 {
        MARGIN_GRID_2D
    } else {
        MARGIN_GRID_3D
    };
    // The people nearest first, with the distance they cannot come within over the horizon.
    let n = c.people();
    let mut robot_speed = 0.0;
    for i in 0..D {
        robot_speed += x_r[D + i].abs().max(c.v_max).powi(2);
    }
    let robot_reach = robot_speed.sqrt() * MARGIN_HORIZON_S;
    let mut near = [(0.0f64, 0usize); MAX_HUMANS];
    for (k, (slot, h)) in near.iter_mut().zip(c.humans).enumerate() {
        let (mut d2, mut vp, mut vo) = (0.0, 0.0, 0.0);
        for i in 0..D {
            d2 += (x_r[i] - h.state[i]).powi(2);
            vp += h.predicted[D + i].powi(2);
            vo += h.state[D + i].powi(2);
        }
        let reach = robot_reach + vp.max(vo).sqrt() * MARGIN_HORIZON_S;
        // A relative margin far above rounding: skipping is decided conservatively.
        *slot = ((d2.sqrt() - reach) * (1.0 - 1e-9) - 1e-9, k);
    }
    let near = &mut near[..n];
    near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut path = [[0.0f64; 3]; MARGIN_STEPS_MAX];
    let mut best = (f64::NEG_INFINITY, f64::INFINITY, *clamped);
    let mut consider = |u: SVector<f64, D>| {
        let (mut p, mut v) = ([0.0f64; 3], [0.0f64; 3]);
        for i in 0..D {
            (p[i], v[i]) = (x_r[i], x_r[D + i]);
        }
        for (s, at) in path.iter_mut().enumerate().take(steps) {
            for i in 0..D {
                let a = if s < hold {
                    u[i].clamp((-c.v_max - v[i]) / dt, (c.v_max - v[i]) / dt)
                } else {
                    0.0
                };
                p[i] += dt * v[i] + 0.5 * dt * dt * a;
                v[i] += dt * a;
            }
            *at = p;
        }
        let mut worst = f64::INFINITY;
        for &(bound, k) in near.iter() {
            if bound > 0.0 && bound * bound > worst {
                break;
            }
            let h = &c.humans[k];
            for (s, at) in path.iter().enumerate().take(steps) {
                let t = (s + 1) as f64 * dt;
                let (mut d2, mut e2) = (0.0, 0.0);
                for (i, &r) in at.iter().enumerate().take(D) {
                    let ph = h.state[i] + t * h.predicted[D + i];
                    let po = h.state[i] + t * h.state[D + i];
                    d2 += (r - ph) * (r - ph);
                    e2 += (r - po) * (r - po);
                }
                worst = worst.min(d2.min(e2));
            }
        }
        let off = (u - clamped).norm_squared();
        if worst > best.0 + 1e-12 || (worst >= best.0 - 1e-12 && off < best.1) {
            best = (worst, off, u);
        }
    };
    consider(*clamped);
    let mut idx = [0usize; 3];
    let total = g.pow(D as u32);
    for c in 0..total {
        let mut r = c;
        for k in idx.iter_mut().take(D) {
            *k = r % g;
            r /= g;
        }
        let u = SVector::<f64, D>::from_fn(|i, _| {
            lo[i] + (hi[i] - lo[i]) * idx[i] as f64 / (g - 1) as f64
        });
        consider(u);
    }
    best.2
}

/// Rows `work[..hard]` hold exactly, the others with the least uniform violation tau: the
/// smallest tau >= 0 (to 2^-40 of the bracket) for which `work[..hard]` and `work[hard..]`
/// shifted by tau have a common point in the box; u is the projection there. `at` satisfies
/// the hard rows, so tau = the largest soft violation at `at` brackets it from above.
fn least_violation_of_the_rest<const D: usize>(
    clamped: &SVector<f64, D>,
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
    work: &mut [Halfspace<D>],
    hard: usize,
    at: &SVector<f64, D>,
) -> Projection<D> {
    // Violations per unit normal, as the solver measures them (it normalises the rows).
    let mut s = [0.0f64; MAX_ROWS];
    let mut high = 0.0f64;
    for (i, h) in work.iter().enumerate().skip(hard) {
        s[i] = h.s;
        let norm = h.l.norm();
        if h.s.is_finite() && norm > 0.0 {
            high = high.max((h.l.dot(at) - h.s) / norm);
        }
    }
    let shifted = |work: &mut [Halfspace<D>], tau: f64| {
        for (i, h) in work.iter_mut().enumerate().skip(hard) {
            h.s = s[i] + tau * h.l.norm();
        }
        solve(clamped, work, lo, hi)
    };
    let mut best = shifted(work, high);
    if !best.feasible {
        // Rounding at the bracket's edge: widen once; failing that, the hard rows alone.
        high = 2.0 * high + 1e-9;
        best = shifted(work, high);
        if !best.feasible {
            return Projection {
                u: *at,
                feasible: false,
            };
        }
    }
    let mut low = 0.0;
    for _ in 0..SHIFT_STEPS {
        let mid = 0.5 * (low + high);
        let p = shifted(work, mid);
        if p.feasible {
            (high, best) = (mid, p);
        } else {
            low = mid;
        }
    }
    Projection {
        u: best.u,
        feasible: false,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector2, Vector4};

    fn row(lx: f64, ly: f64, s: f64) -> Halfspace<2> {
        Halfspace {
            l: Vector2::new(lx, ly),
            s,
        }
    }

    /// The largest violation per unit normal of `rows` at u.
    fn worst(rows: &[Halfspace<2>], u: &Vector2<f64>) -> f64 {
        rows.iter()
            .map(|h| (h.l.dot(u) - h.s) / h.l.norm())
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Against a brute-force search over a fine grid of the box: the hard rows hold, and the
    /// others' largest violation is the smallest any control satisfying the hard rows has.
    #[test]
    fn the_rest_is_violated_least_given_the_rows_that_hold() {
        let (lo, hi) = (Vector2::new(-2.0, -2.0), Vector2::new(2.0, 2.0));
        // Hard: u_x >= 1. Soft: u_x <= 0 (conflicts), u_y <= -1 + u_x / 2, u_y >= 0.5.
        let mut work = [
            row(-1.0, 0.0, -1.0),
            row(2.0, 0.0, 0.0),
            row(-0.5, 1.0, -1.0),
            row(0.0, -3.0, -1.5),
        ];
        let original = work;
        let r = Vector2::new(-1.0, 1.0);
        let at = Vector2::new(1.0, 1.0);
        let p = least_violation_of_the_rest(&r, &lo, &hi, &mut work, 1, &at);
        assert!(!p.feasible);
        assert!(original[0].l.dot(&p.u) <= original[0].s + 1e-9, "{}", p.u);
        let mut best = f64::INFINITY;
        let steps = 800;
        for i in 0..=steps {
            for j in 0..=steps {
                let u = Vector2::new(
                    -2.0 + 4.0 * i as f64 / steps as f64,
                    -2.0 + 4.0 * j as f64 / steps as f64,
                );
                if original[0].l.dot(&u) <= original[0].s {
                    best = best.min(worst(&original[1..], &u));
                }
            }
        }
        let got = worst(&original[1..], &p.u);
        assert!(got <= best + 1e-6, "{got} vs grid {best}");
        assert!(
            got >= best - 0.01,
            "{got} vs grid {best}: the grid is 0.005 fine"
        );
    }

    /// A person at `x` walking on at their velocity, with a small Sigma_H (the monitor's
    /// crowd tests use it too).
    pub(crate) fn belief(x: Vector4<f64>) -> HumanBelief<4> {
        HumanBelief {
            state: x,
            predicted: Vector4::new(x[0] + 0.1 * x[2], x[1] + 0.1 * x[3], x[2], x[3]),
            covariance: Matrix4::identity() * 1e-3,
            residual: Matrix4::zeros(),
            w: 1e-4,
        }
    }

    /// The smallest distance to `people` over 2 s of a robot from `x_r` that accelerates at
    /// `u` for 0.3 s (each axis' speed within 2 m/s) and then coasts, each person walking on
    /// at their velocity.
    fn closest_over_horizon(
        x_r: &Vector4<f64>,
        u: &Vector2<f64>,
        people: &[HumanBelief<4>],
    ) -> f64 {
        let (mut p, mut v) = (Vector2::new(x_r[0], x_r[1]), Vector2::new(x_r[2], x_r[3]));
        let mut least = f64::INFINITY;
        for s in 1..=20 {
            let before = v;
            if s <= 3 {
                v = (v + u * 0.1).map(|x| x.clamp(-2.0, 2.0));
            }
            p += (before + v) * 0.05;
            let t = s as f64 * 0.1;
            for h in people {
                let q = Vector2::new(h.state[0] + t * h.state[2], h.state[1] + t * h.state[3]);
                least = least.min((p - q).norm());
            }
        }
        least
    }

    fn conflict<'a>(x_r: Vector4<f64>, people: &'a [HumanBelief<4>]) -> Conflict<'a, 2, 4> {
        let (lo, hi) = crate::dynamics::control_box::<2, 4>(&x_r, 0.1, 10.0, 2.0);
        Conflict {
            clamped: Vector2::new(2.4, -1.6),
            lo,
            hi,
            x_r,
            humans: people,
            evals: &[],
            rows: &[],
            per_person: 2,
            d_min: 2.0,
            v_max: 2.0,
        }
    }

    /// The crowd suite's worst episode in miniature (seed 0, 16 people, episode 218, the
    /// people within 6 m): a robot drifting at 0.46 m/s between a person above it walking down
    /// and one below walking up, others around. Coasting comes within 0.6 m of someone in 2 s;
    /// the fallback's escape keeps more than 1.7 m (held for one period and then coasting, the
    /// design before chose u = (0, 2) and came within 0.82 m). People too far to matter
    /// change nothing, bit for bit.
    #[test]
    fn two_people_closing_from_either_side_are_escaped() {
        let x_r = Vector4::new(0.0, 0.0, 0.44, 0.12);
        let people = [
            (3.09, -4.95, -0.27, -0.74),
            (-0.62, 2.52, -0.15, -0.9),
            (2.85, 1.13, -0.78, -0.25),
            (-2.96, 0.83, 0.89, -0.59),
            (3.55, 0.01, 1.04, 0.33),
            (-0.33, -2.74, 0.3, 1.24),
            (0.98, -5.43, -0.93, 0.46),
            (-3.98, 0.05, -0.28, 0.91),
            (-1.8, -4.53, 0.23, 1.16),
            (2.07, -3.91, 0.93, -0.27),
        ]
        .map(|(x, y, vx, vy)| belief(Vector4::new(x, y, vx, vy)));
        let coast = closest_over_horizon(&x_r, &Vector2::zeros(), &people);
        assert!(coast < 0.6, "coasting comes within {coast} m");
        let u = max_min_margin(&conflict(x_r, &people));
        let kept = closest_over_horizon(&x_r, &u, &people);
        assert!(kept > 1.7, "u = {u:?} keeps {kept} m");
        let mut crowd: Vec<_> = people.to_vec();
        for k in 0..100 {
            let a = k as f64 * 0.7;
            crowd.push(belief(Vector4::new(
                30.0 * a.cos(),
                30.0 * a.sin(),
                1.5 * a.sin(),
                -1.5,
            )));
        }
        assert_eq!(max_min_margin(&conflict(x_r, &crowd)), u);
    }

    #[test]
    fn urgency_orders_by_time_to_collision_then_distance() {
        let robot = Vector4::new(0.0, 0.0, 0.0, 0.0);
        let p = crate::safety::index::tests::params();
        let eval = |h: &HumanBelief<4>| {
            crate::safety::index::evaluate::<2, 4>(&p, &robot, &h.state, &h.covariance)
        };
        // 4 m away closing at 1 m/s: (4 - 2) / 1 = 2 s.
        let a = belief(Vector4::new(4.0, 0.0, -1.0, 0.0));
        let (ttc, d) = urgency::<2, 4>(&robot, &a, &eval(&a), 2.0);
        assert!(
            (ttc - 2.0).abs() < 1e-12 && (d - 4.0).abs() < 1e-12,
            "{ttc} {d}"
        );
        // Walking away, but the model predicts it turns back at 0.5 m/s: (3 - 2) / 0.5 = 2 s.
        let mut b = belief(Vector4::new(0.0, 3.0, 0.0, 0.2));
        b.predicted[3] = -0.5;
        let (ttc, _) = urgency::<2, 4>(&robot, &b, &eval(&b), 2.0);
        assert!((ttc - 2.0).abs() < 1e-12, "{ttc}");
        // Standing: never, whatever the distance.
        let s = belief(Vector4::new(2.1, 0.0, 0.0, 0.0));
        assert_eq!(urgency::<2, 4>(&robot, &s, &eval(&s), 2.0).0, f64::INFINITY);
    }
}
