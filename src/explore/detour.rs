//! The detour reference (`explore.neutral = "detour"`): the risk-neutral feedback of the paper,
//! u = -K (x_R - x_G^R) = k_v (v* - v_R) with the velocity target v* = (k_p / k_v)(x_G^R - p_R),
//! steered to a velocity target that keeps clear of where the people are going.
//!
//! Why: the safety monitor only filters the reference. The paper's reference drives straight at
//! the goal, into a crowd that crosses its path, and the monitor then brakes at every person in
//! turn (infeasible steps among several people, slow crossings). A reference that looks a few
//! seconds ahead and goes around people avoids most conflicts before the monitor has to act.
//! The monitor still guards whatever this chooses; this module only changes where the robot
//! tries to go.
//!
//! The search (a dynamic-window style search over velocity targets, Fox, Burgard and Thrun
//! 1997): the robot's path under u = k_v (v_c - v_R) for a constant target v_c is
//! p_R(t) = p_R + v_c t + (v_R - v_c)(1 - e^{-k_v t}) / k_v; each person walks on at the
//! velocity the model predicts for them. The closest approach over the horizon is computed
//! exactly on the piecewise-linear path through the knots `KNOTS` (times relative to the
//! horizon). If the paper's own target v* keeps `clearance` (d_min + `explore.detour_margin`)
//! from everyone over the horizon, the reference is the paper's, bit for bit; otherwise the
//! target of the candidates (v* and `HEADINGS` directions around the goal's at the preferred
//! speed and half of it, and standing still) with the best score
//!
//!   progress towards the goal over the horizon - `DEFICIT_WEIGHT` x (clearance - closest
//!   approach to anyone)^+ - `CHANGE_WEIGHT` x |v_c - v_R|
//!
//! (the last term keeps the choice steady from step to step without state). With fewer than
//! `CROWD` people within reach it is the paper's reference without a search. No allocation;
//! at most `CANDIDATES` x (people within reach) closest approaches, far fewer by branch and
//! bound (the same choice as the full search: a test compares them).

use super::risk_neutral;
use crate::config::Config;
use crate::safety::belief::HumanBelief;
use nalgebra::SVector;

/// Headings tried on each side of the goal's direction (steps of `HEADING_STEP`, up to 180
/// degrees).
pub const HEADINGS: usize = 9;
/// Angle between neighbouring headings (rad, 20 degrees).
pub const HEADING_STEP: f64 = std::f64::consts::PI / HEADINGS as f64;
/// Speeds tried, relative to the preferred speed (standing still is tried as well).
pub const SPEEDS: [f64; 2] = [1.0, 0.5];
/// Knots of the piecewise-linear paths, as fractions of the horizon (denser early, where the
/// robot's lag bends its path).
pub const KNOTS: [f64; 5] = [0.0, 1.0 / 6.0, 1.0 / 3.0, 0.5, 1.0];
/// Metres of progress one metre of clearance deficit costs (chosen on the crowd suite's seed 0,
/// 200 episodes, among 1 to 30: docs/safety.md, "Crowds").
pub const DEFICIT_WEIGHT: f64 = 16.0;
/// Metres of progress one m/s of change in velocity target costs (seconds; chosen as above
/// among 0 to 0.6).
pub const CHANGE_WEIGHT: f64 = 0.3;
/// People whose distance bound is kept per step (on the stack); any beyond are always
/// evaluated exactly.
pub const SLACK_PEOPLE: usize = 128;
/// Targets one planar search scores at most: v*, standing still, and each speed straight at
/// the goal and at `HEADINGS` turns on either side (in 3-D the turns lie in two planes).
pub const CANDIDATES: usize = 2 + SPEEDS.len() * (1 + 2 * HEADINGS);

/// What the detour search needs besides the states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detour {
    /// k_p of K (1/s^2).
    pub k_p: f64,
    /// k_v of K (1/s): the robot's velocity lag (0: no target to steer, the paper's
    /// reference).
    pub k_v: f64,
    /// The fastest target speed (m/s).
    pub top_speed: f64,
    /// The distance to keep from everyone over the horizon (m).
    pub clearance: f64,
    /// How far ahead the paths are compared (s).
    pub horizon: f64,
    /// The fewest people within reach for which the robot detours (fewer: the paper's
    /// reference; `CROWD`).
    pub crowd: usize,
}

/// The fewest people within reach for which the agent's detour engages: one person's
/// constraints rarely conflict and the monitor's projection is already the smallest safe
/// change of the paper's reference; a detour then only lengthens the path (measured in
/// docs/safety.md, "Crowds").
pub const CROWD: usize = 2;

/// One candidate's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetourChoice<const D: usize> {
    /// The velocity target chosen.
    pub target: SVector<f64, D>,
    /// The reference u = k_v (target - v_R).
    pub u: SVector<f64, D>,
    /// The chosen target's closest approach to anyone over the horizon, capped at the
    /// clearance (m; NaN: not searched, with k_v = 0 or fewer than `crowd` people near).
    pub closest: f64,
    /// Whether the paper's reference was kept (its path was clear, too few people were near,
    /// or it scored best).
    pub paper: bool,
}

impl Detour {
    /// The search the configuration asks for: the robot's gains and speed limit, d_min +
    /// `explore.detour_margin`, `explore.detour_horizon`, and `CROWD`.
    pub fn from_config(c: &Config) -> Self {
        Detour {
            k_p: c.robot.k_p,
            k_v: c.robot.k_v,
            top_speed: c.robot.v_max,
            clearance: c.safety.d_min + c.explore.detour_margin,
            horizon: c.explore.detour_horizon,
            crowd: CROWD,
        }
    }

    /// The paper's velocity target v* = (k_p / k_v)(x_G^R - p_R) and its reference.
    fn paper_target<const D: usize, const N: usize>(
        &self,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        SVector::from_fn(|i, _| self.k_p / self.k_v * (goal[i] - x_r[i]))
    }

    /// The robot's displacement factors (1 - e^{-k_v t}) / k_v at the knots.
    fn lags(&self) -> [f64; KNOTS.len()] {
        KNOTS.map(|f| (1.0 - (-self.k_v * f * self.horizon).exp()) / self.k_v)
    }

    /// The reference for a robot in state `x_r` ([p; v]) going to `goal` among `people`.
    pub fn choose<const D: usize, const N: usize>(
        &self,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
        people: &[HumanBelief<N>],
    ) -> DetourChoice<D> {
        let p = SVector::<f64, D>::from_fn(|i, _| x_r[i]);
        let v = SVector::<f64, D>::from_fn(|i, _| x_r[D + i]);
        let paper_u = || risk_neutral::<D, N>(x_r, goal, self.k_p, self.k_v);
        if self.k_v <= 0.0 || self.k_v.is_nan() {
            // Without a velocity gain the feedback has no velocity target to steer.
            return DetourChoice {
                target: v,
                u: paper_u(),
                closest: f64::NAN,
                paper: true,
            };
        }
        // The paper's target, as fast as the robot can go (per axis, as the control box
        // limits it): far from the goal v* itself is many times the speed limit.
        let star = self
            .paper_target(x_r, goal)
            .map(|c| c.clamp(-self.top_speed, self.top_speed));
        let lags = self.lags();
        let lag_end = lags[KNOTS.len() - 1];
        let speed = star.norm().min(self.top_speed);
        // How far each person can be from the robot whatever it does, in one number per
        // person: over the horizon the relative path moves at most (|v_c| + |v_H|) T +
        // |v_R - v_c| (1 - e^{-k_v T}) / k_v from where it starts (the segments between the
        // knots too: they are convex combinations of points within that bound), so person i
        // cannot come closer than slack_i - reach(v_c) with slack_i = |p_R - p_H,i| - |v_H,i| T.
        let mut slack = [f64::NEG_INFINITY; SLACK_PEOPLE];
        for (s, h) in slack.iter_mut().zip(people) {
            let (ph, vh) = walking::<D, N>(h);
            *s = (p - ph).norm() - vh.norm() * self.horizon;
        }
        let slack_of = |i: usize| slack.get(i).copied().unwrap_or(f64::NEG_INFINITY);
        // The closest approach to anyone along `target`'s path, capped at the clearance (only
        // a deficit counts); None as soon as someone comes within `floor`.
        let closest = |target: &SVector<f64, D>, floor: f64| -> Option<f64> {
            // How far the robot's part of the relative path can move: |v_R - v_c| (1 -
            // e^{-k_v T}) / k_v from its lag, |v_c| T from the target itself.
            let bend = (v - target).norm() * lag_end;
            let r = target.norm() * self.horizon + bend;
            let mut approach = self.clearance;
            for (i, h) in people.iter().enumerate() {
                if slack_of(i) - r >= approach {
                    continue;
                }
                // The same bound with this person's velocity relative to the target's: the
                // relative path starts |p_R - p_H| away and drifts at most |v_c - v_H| T +
                // |v_R - v_c| (1 - e^{-k_v T}) / k_v from there.
                let (ph, vh) = walking::<D, N>(h);
                let drift = (target - vh).norm() * self.horizon + bend;
                if (p - ph).norm() - drift >= approach {
                    continue;
                }
                approach = approach.min(self.closest_approach(&p, &v, target, h, &lags));
                if approach <= floor {
                    return None;
                }
            }
            Some(approach)
        };
        // Who can come within the clearance whatever the target (any target is at most
        // `speed` <= |star| fast): with fewer than `crowd` of them, the paper's reference.
        let widest = star.norm() * self.horizon + (v.norm() + star.norm()) * lag_end;
        let in_reach = people
            .iter()
            .enumerate()
            .filter(|&(i, _)| slack_of(i) - widest < self.clearance)
            .take(self.crowd)
            .count();
        let keep_paper = |closest: f64| DetourChoice {
            target: star,
            // Written as `explore::risk_neutral` writes it: the same bits.
            u: paper_u(),
            closest,
            paper: true,
        };
        if in_reach < self.crowd {
            return keep_paper(f64::NAN);
        }
        let paper = closest(&star, f64::NEG_INFINITY).unwrap_or(f64::NEG_INFINITY);
        if paper >= self.clearance {
            return keep_paper(paper);
        }
        let to_goal = (goal - p).norm();
        // A target's score without its clearance deficit: an upper bound of its score.
        let unpenalized = |target: &SVector<f64, D>| {
            let end = p + target * self.horizon + (v - target) * lag_end;
            let progress = to_goal - (goal - end).norm();
            progress - CHANGE_WEIGHT * (target - v).norm()
        };
        let score = |bound: f64, approach: f64| {
            bound - DEFICIT_WEIGHT * (self.clearance - approach).max(0.0)
        };
        let mut best = (star, paper, score(unpenalized(&star), paper));
        // Only a strictly better score replaces the best so far, so a target is dropped as
        // soon as it cannot be: when even a clear path would not beat the best, or when
        // someone's approach already costs it the difference (branch and bound: the same
        // choice as scoring every target against everyone). The most promising targets come
        // first: straight at the goal, then turning away from it, standing still last.
        let mut offer = |target: SVector<f64, D>| {
            let bound = unpenalized(&target);
            if bound <= best.2 {
                return;
            }
            let floor = self.clearance - (bound - best.2) / DEFICIT_WEIGHT;
            if let Some(approach) = closest(&target, floor) {
                let s = score(bound, approach);
                if s > best.2 {
                    best = (target, approach, s);
                }
            }
        };
        if speed > 0.0 {
            let ahead = star / star.norm();
            for f in SPEEDS {
                offer(ahead * (f * speed));
            }
            let sides = perpendiculars(&ahead);
            for j in 1..=HEADINGS {
                let (sin, cos) = (j as f64 * HEADING_STEP).sin_cos();
                for side in sides.iter().flatten() {
                    for sign in [1.0, -1.0] {
                        let dir = ahead * cos + side * (sign * sin);
                        for f in SPEEDS {
                            offer(dir * (f * speed));
                        }
                    }
                }
            }
        }
        offer(SVector::zeros());
        let (target, closest, _) = best;
        let paper = target == star;
        DetourChoice {
            target,
            u: if paper {
                paper_u()
            } else {
                (target - v) * self.k_v
            },
            closest,
            paper,
        }
    }

    /// The smallest distance between the robot following `target` and person `h` walking on
    /// at their predicted velocity, over the horizon, on the piecewise-linear paths through
    /// the knots.
    fn closest_approach<const D: usize, const N: usize>(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        target: &SVector<f64, D>,
        h: &HumanBelief<N>,
        lags: &[f64; KNOTS.len()],
    ) -> f64 {
        let (ph, vh) = walking::<D, N>(h);
        let r0 = p - ph;
        let drift = target - vh;
        let bend = v - target;
        let at = |m: usize| r0 + drift * (KNOTS[m] * self.horizon) + bend * lags[m];
        let mut a = at(0);
        let mut best = a.norm_squared();
        for m in 1..KNOTS.len() {
            let b = at(m);
            best = best.min(segment_distance_squared(&a, &b));
            a = b;
        }
        best.sqrt()
    }
}

/// Where person `h` is and the velocity the model predicts they walk on at.
fn walking<const D: usize, const N: usize>(
    h: &HumanBelief<N>,
) -> (SVector<f64, D>, SVector<f64, D>) {
    (
        SVector::from_fn(|i, _| h.state[i]),
        SVector::from_fn(|i, _| h.predicted[D + i]),
    )
}

/// The squared distance from the origin to the segment from `a` to `b`.
fn segment_distance_squared<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> f64 {
    let d = b - a;
    let dd = d.norm_squared();
    let s = if dd > 0.0 {
        (-a.dot(&d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * s).norm_squared()
}

/// Unit vectors orthogonal to `ahead` and to each other, in the planes the headings turn in:
/// one in 2-D, two in 3-D (a horizontal one first), none in 1-D.
fn perpendiculars<const D: usize>(ahead: &SVector<f64, D>) -> [Option<SVector<f64, D>>; 2] {
    let mut out: [Option<SVector<f64, D>>; 2] = [None, None];
    let mut found = 0;
    for axis in 0..D {
        if found == 2 || found + 1 == D {
            break;
        }
        // Gram-Schmidt of the axes against `ahead` and what was found.
        let mut e = SVector::<f64, D>::zeros();
        e[(axis + 1) % D] = 1.0;
        e -= ahead * ahead.dot(&e);
        for f in out.iter().flatten() {
            e -= f * f.dot(&e);
        }
        let n = e.norm();
        if n > 1e-6 {
            out[found] = Some(e / n);
            found += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};

    fn detour() -> Detour {
        Detour {
            k_p: 1.5,
            k_v: 1.7,
            top_speed: 2.0,
            clearance: 2.5,
            horizon: 3.0,
            crowd: 1,
        }
    }

    fn person(p: [f64; 2], v: [f64; 2]) -> HumanBelief<4> {
        let state = Vector4::new(p[0], p[1], v[0], v[1]);
        HumanBelief {
            state,
            predicted: state,
            ..HumanBelief::none()
        }
    }

    #[test]
    fn with_nobody_in_reach_the_reference_is_the_papers_bit_for_bit() {
        let x_r = Vector4::new(-9.0, 0.3, 0.4, -0.2);
        let goal = Vector2::new(9.0, 0.0);
        let far = [person([0.0, 40.0], [0.0, -1.0])];
        let c = detour().choose(&x_r, &goal, &far);
        assert!(c.paper);
        assert_eq!(c.u, risk_neutral::<2, 4>(&x_r, &goal, 1.5, 1.7));
        // Not searched: nobody can come within the clearance.
        assert!(c.closest.is_nan());
        // People near but off the path: searched, clear, the paper's again.
        let beside = [
            person([-6.0, 6.0], [0.0, 0.0]),
            person([-4.0, -6.0], [0.0, 0.0]),
        ];
        let c = Detour {
            crowd: 2,
            ..detour()
        }
        .choose(&x_r, &goal, &beside);
        assert!(c.paper);
        assert_eq!(c.u, risk_neutral::<2, 4>(&x_r, &goal, 1.5, 1.7));
        assert_eq!(c.closest, detour().clearance);
    }

    #[test]
    fn a_person_standing_on_the_straight_path_is_passed_at_the_clearance() {
        // Robot moving at 1.5 m/s towards a goal 18 m away; a person stands 4 m ahead.
        let x_r = Vector4::new(-4.0, 0.0, 1.5, 0.0);
        let goal = Vector2::new(14.0, 0.0);
        let d = detour();
        let c = d.choose(&x_r, &goal, &[person([0.0, 0.0], [0.0, 0.0])]);
        assert!(!c.paper);
        // It turns aside, keeps going forward, and its predicted path is clear.
        assert!(c.target[1].abs() > 0.3, "target {:?}", c.target);
        assert!(c.target[0] > 0.0, "target {:?}", c.target);
        assert!(c.closest >= d.clearance - 0.3, "closest {}", c.closest);
    }

    #[test]
    fn the_closest_approach_matches_a_fine_sampling_of_the_same_paths() {
        let d = detour();
        let p = Vector2::new(-3.0, 0.5);
        let v = Vector2::new(1.2, -0.3);
        let target = Vector2::new(0.8, 1.1);
        let h = person([1.0, -2.0], [-0.4, 0.9]);
        let lags = d.lags();
        let exact = d.closest_approach(&p, &v, &target, &h, &lags);
        // Independent: sample the piecewise-linear relative path densely.
        let knot = |m: usize| {
            let t = KNOTS[m] * d.horizon;
            let pr = p + target * t + (v - target) * lags[m];
            let ph = Vector2::new(1.0 - 0.4 * t, -2.0 + 0.9 * t);
            pr - ph
        };
        let mut sampled = f64::INFINITY;
        for m in 1..KNOTS.len() {
            let (a, b) = (knot(m - 1), knot(m));
            for s in 0..=10_000 {
                let f = s as f64 / 10_000.0;
                sampled = sampled.min((a + (b - a) * f).norm());
            }
        }
        assert!(exact <= sampled + 1e-12);
        assert!(sampled - exact < 1e-6, "exact {exact}, sampled {sampled}");
        // And the knots lie on the true lagged path p_R(t) = p + v_c t + (v - v_c)(1 - e^{-k t})/k.
        let t = 0.5 * d.horizon;
        let true_pr = p + target * t + (v - target) * ((1.0 - (-1.7 * t).exp()) / 1.7);
        let ph = Vector2::new(1.0 - 0.4 * t, -2.0 + 0.9 * t);
        assert!((knot(3) - (true_pr - ph)).norm() < 1e-12);
    }

    #[test]
    fn when_every_direction_is_blocked_the_robot_prefers_standing_to_walking_into_people() {
        // People closing in from ahead at walking speed on a collision course.
        let x_r = Vector4::new(0.0, 0.0, 0.0, 0.0);
        let goal = Vector2::new(10.0, 0.0);
        let d = detour();
        let ahead = [
            person([3.0, 0.0], [-1.0, 0.0]),
            person([3.0, 1.5], [-1.0, 0.0]),
            person([3.0, -1.5], [-1.0, 0.0]),
        ];
        let c = d.choose(&x_r, &goal, &ahead);
        assert!(!c.paper);
        assert!(c.target[0] < 1.0, "target {:?}", c.target);
        let straight = d.closest_approach(
            &Vector2::zeros(),
            &Vector2::zeros(),
            &d.paper_target::<2, 4>(&x_r, &goal),
            &ahead[0],
            &d.lags(),
        );
        assert!(c.closest > straight);
    }

    #[test]
    fn the_perpendiculars_are_orthonormal_to_the_direction() {
        let a3 = nalgebra::Vector3::new(0.3, -0.4, 0.866).normalize();
        let [e1, e2] = perpendiculars(&a3);
        let (e1, e2) = (e1.unwrap(), e2.unwrap());
        for (x, y) in [(e1, a3), (e2, a3), (e1, e2)] {
            assert!(x.dot(&y).abs() < 1e-12);
        }
        assert!((e1.norm() - 1.0).abs() < 1e-12 && (e2.norm() - 1.0).abs() < 1e-12);
        let a2 = Vector2::new(0.6, 0.8);
        let [f1, f2] = perpendiculars(&a2);
        assert!(f1.unwrap().dot(&a2).abs() < 1e-12 && f2.is_none());
    }

    /// Every target of `choose`, in its order, and the full search: every target scored
    /// against every person exactly, no bound.
    fn full_search(
        d: &Detour,
        x_r: &Vector4<f64>,
        goal: &Vector2<f64>,
        people: &[HumanBelief<4>],
    ) -> Vector2<f64> {
        let p = x_r.fixed_rows::<2>(0).into_owned();
        let v = x_r.fixed_rows::<2>(2).into_owned();
        let star = d
            .paper_target::<2, 4>(x_r, goal)
            .map(|c| c.clamp(-d.top_speed, d.top_speed));
        let lags = d.lags();
        let lag_end = lags[KNOTS.len() - 1];
        let score = |t: &Vector2<f64>| {
            let approach = people
                .iter()
                .map(|h| d.closest_approach(&p, &v, t, h, &lags))
                .fold(f64::INFINITY, f64::min);
            let end = p + t * d.horizon + (v - t) * lag_end;
            let bound = (goal - p).norm() - (goal - end).norm() - CHANGE_WEIGHT * (t - v).norm();
            bound - DEFICIT_WEIGHT * (d.clearance - approach).max(0.0)
        };
        let speed = star.norm().min(d.top_speed);
        let ahead = star / star.norm();
        let side = Vector2::new(-ahead[1], ahead[0]);
        let mut targets = vec![];
        for f in SPEEDS {
            targets.push(ahead * (f * speed));
        }
        for j in 1..=HEADINGS {
            let (sin, cos) = (j as f64 * HEADING_STEP).sin_cos();
            for sign in [1.0, -1.0] {
                for f in SPEEDS {
                    targets.push((ahead * cos + side * (sign * sin)) * (f * speed));
                }
            }
        }
        targets.push(Vector2::zeros());
        let mut best = (star, score(&star));
        for t in targets {
            let s = score(&t);
            if s > best.1 {
                best = (t, s);
            }
        }
        best.0
    }

    #[test]
    fn the_bounded_search_chooses_what_scoring_every_target_against_everyone_chooses() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let d = detour();
        let mut detours = 0;
        for _ in 0..500 {
            let x_r = Vector4::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            );
            let goal = Vector2::new(rng.random_range(-12.0..12.0), rng.random_range(-12.0..12.0));
            let n = rng.random_range(2..12);
            let people: Vec<_> = (0..n)
                .map(|_| {
                    person(
                        [rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0)],
                        [rng.random_range(-1.4..1.4), rng.random_range(-1.4..1.4)],
                    )
                })
                .collect();
            let c = d.choose(&x_r, &goal, &people);
            if c.paper && c.closest >= d.clearance {
                continue;
            }
            detours += 1;
            // The same target (built along the same turns, up to the last bit of the sides).
            let full = full_search(&d, &x_r, &goal, &people);
            assert!((c.target - full).norm() < 1e-12, "{} vs {full}", c.target);
        }
        // Most scenes need a detour: the comparison is not vacuous.
        assert!(detours > 250, "{detours}");
    }

    #[test]
    fn one_person_alone_never_changes_the_papers_reference() {
        let x_r = Vector4::new(-4.0, 0.0, 1.5, 0.0);
        let goal = Vector2::new(14.0, 0.0);
        let d = Detour {
            crowd: CROWD,
            ..detour()
        };
        let blocking = person([0.0, 0.0], [0.0, 0.0]);
        let c = d.choose(&x_r, &goal, &[blocking]);
        assert!(c.paper && c.closest.is_nan());
        assert_eq!(c.u, risk_neutral::<2, 4>(&x_r, &goal, 1.5, 1.7));
        // A second person far behind is not near: still the paper's.
        let behind = person([-30.0, 0.0], [0.0, 0.0]);
        assert!(d.choose(&x_r, &goal, &[blocking, behind]).paper);
        // A second person near the path makes it a crowd: the robot goes around.
        let beside = person([2.0, 3.0], [0.0, 0.0]);
        assert!(!d.choose(&x_r, &goal, &[blocking, beside]).paper);
    }
}
