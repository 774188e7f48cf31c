//! Reference controls (paper Section VI): risk-neutral feedback, and the risk-seeking /
//! risk-averse optimizers of an objective J(u) over the control box (`objective`: the
//! paper's J(u) = ||Sigma_theta(k+2)|| and the information gain).
//!
//! The optimizer is a bounded, deterministic search: the risk-neutral reference (the anchor),
//! a grid of `grid`^D points, `samples` seeded random points, then `refine` rounds of pattern
//! search with halving steps around the best point. Ties in J (for example under intrinsic
//! uncertainty, where the estimated features do not depend on the robot and J is constant)
//! go to the candidate nearest the anchor, so exploration then falls back to the risk-neutral
//! reference instead of an arbitrary box corner.
//!
//! Goal-aware exploration (the default; `explore.goal_aware`): the search runs over the control
//! box intersected with the ball of radius `trust` |u_n| around the box-clamped risk-neutral
//! reference u_n. Candidates are mapped into that region by the radial projection onto the
//! ball followed by the clamp to the box (the clamp is non-expansive and fixes u_n, so the
//! result stays in the ball). With trust < 1 every reference keeps a positive component along
//! u_n (u . u_n >= (1 - trust) |u_n|^2): the robot explores on its way to the goal instead of
//! abandoning it, and the region shrinks to u_n as the robot settles at the goal. Why this
//! over a weighted objective: J's scale changes by orders of magnitude over a run, so a fixed
//! weight would be either ignored or dominant; a relative trust region has one meaning.

pub mod detour;
pub mod objective;

use crate::config::ExploreConfig;
use nalgebra::SVector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Relative difference in J under which two candidates count as tied.
pub const TIE_TOL: f64 = 1e-12;

/// How many of a step's latest candidates `optimize` remembers, to take the J of a candidate
/// met again instead of evaluating it twice (a step of the defaults has 46 candidates).
const RECENT: usize = 64;

/// Risk-neutral reference u = -K (x_R - x_G^R), K = [k_p I, k_v I].
pub fn risk_neutral<const D: usize, const N: usize>(
    x_r: &SVector<f64, N>,
    goal: &SVector<f64, D>,
    k_p: f64,
    k_v: f64,
) -> SVector<f64, D> {
    SVector::from_fn(|i, _| -k_p * (x_r[i] - goal[i]) - k_v * x_r[D + i])
}

/// The risk-neutral reference clamped to this step's control box, with no monitor: how the
/// held-out rollouts drive the robot.
pub fn risk_neutral_in_box<const D: usize, const N: usize>(
    x_r: &SVector<f64, N>,
    goal: &SVector<f64, D>,
    robot: &crate::config::RobotConfig,
    dt: f64,
) -> SVector<f64, D> {
    let u = risk_neutral::<D, N>(x_r, goal, robot.k_p, robot.k_v);
    let (lo, hi) = crate::dynamics::control_box::<D, N>(x_r, dt, robot.u_max, robot.v_max);
    SVector::from_fn(|i, _| u[i].clamp(lo[i], hi[i]))
}

/// Best candidate so far, with the tie rule.
struct Best<const D: usize> {
    u: SVector<f64, D>,
    j: f64,
    dist: f64,
    maximize: bool,
}

impl<const D: usize> Best<D> {
    fn offer(&mut self, u: SVector<f64, D>, j: f64, anchor: &SVector<f64, D>) -> bool {
        if !j.is_finite() {
            return false;
        }
        let tol = TIE_TOL * self.j.abs().max(j.abs()).max(f64::MIN_POSITIVE);
        let diff = if self.maximize {
            j - self.j
        } else {
            self.j - j
        };
        let dist = (u - anchor).norm_squared();
        let better = !self.j.is_finite() || diff > tol || (diff.abs() <= tol && dist < self.dist);
        if better {
            *self = Best {
                u,
                j,
                dist,
                maximize: self.maximize,
            };
        }
        better
    }
}

/// The exploration's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exploration<const D: usize> {
    /// The chosen reference.
    pub u: SVector<f64, D>,
    /// J at `u` (NaN if no candidate had a finite J).
    pub objective: f64,
    /// J at the box-clamped anchor (the risk-neutral reference).
    pub objective_anchor: f64,
}

/// argmax (or argmin) of `objective` over the box [lo, hi], or over the box intersected with
/// the ball of radius `radius` around the clamped anchor when `radius` is finite.
#[allow(clippy::too_many_arguments)]
pub fn optimize<const D: usize>(
    cfg: &ExploreConfig,
    rng: &mut ChaCha8Rng,
    maximize: bool,
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
    anchor: &SVector<f64, D>,
    radius: f64,
    mut objective: impl FnMut(&SVector<f64, D>) -> f64,
) -> Exploration<D> {
    let anchor = SVector::<f64, D>::from_fn(|i, _| anchor[i].clamp(lo[i], hi[i]));
    // The search box: the control box, within the ball's bounding box when there is a ball.
    let (lo, hi) = if radius.is_finite() {
        (
            SVector::<f64, D>::from_fn(|i, _| lo[i].max(anchor[i] - radius)),
            SVector::<f64, D>::from_fn(|i, _| hi[i].min(anchor[i] + radius)),
        )
    } else {
        (*lo, *hi)
    };
    let (lo, hi) = (&lo, &hi);
    let region = |u: SVector<f64, D>| {
        if !radius.is_finite() {
            return u;
        }
        let off = u - anchor;
        let len = off.norm();
        let u = if len > radius {
            anchor + off * (radius / len)
        } else {
            u
        };
        SVector::<f64, D>::from_fn(|i, _| u[i].clamp(lo[i], hi[i]))
    };
    // The region maps several grid points, and refinement steps at the box's edge, to a
    // candidate already evaluated (about 5% of a step's candidates on the bench's scene): its
    // J is taken again, the same bits, from the last `RECENT` candidates.
    let mut recent = [(SVector::<f64, D>::zeros(), 0.0); RECENT];
    let mut evaluated = 0usize;
    let mut objective = |u: SVector<f64, D>| {
        let u = region(u);
        let same = |v: &SVector<f64, D>| {
            v.iter()
                .zip(u.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
        };
        if let Some(&(_, j)) = recent[..evaluated.min(RECENT)]
            .iter()
            .find(|(v, _)| same(v))
        {
            return (u, j);
        }
        let j = objective(&u);
        recent[evaluated % RECENT] = (u, j);
        evaluated += 1;
        (u, j)
    };
    let mut best = Best {
        u: anchor,
        j: f64::NAN,
        dist: 0.0,
        maximize,
    };
    let (_, objective_anchor) = objective(anchor);
    best.offer(anchor, objective_anchor, &anchor);
    if radius <= 0.0 {
        return Exploration {
            u: anchor,
            objective: objective_anchor,
            objective_anchor,
        };
    }
    let g = cfg.grid;
    let total = g.pow(D as u32);
    for idx in 0..total {
        let mut rest = idx;
        let u = SVector::<f64, D>::from_fn(|i, _| {
            let k = rest % g;
            rest /= g;
            lo[i] + (hi[i] - lo[i]) * k as f64 / (g - 1) as f64
        });
        let (u, j) = objective(u);
        best.offer(u, j, &anchor);
    }
    for _ in 0..cfg.samples {
        let u = SVector::<f64, D>::from_fn(|i, _| lo[i] + (hi[i] - lo[i]) * rng.random::<f64>());
        let (u, j) = objective(u);
        best.offer(u, j, &anchor);
    }
    let mut step = (hi - lo) / (2.0 * (g - 1) as f64);
    for _ in 0..cfg.refine {
        let centre = best.u;
        for i in 0..D {
            for sign in [-1.0, 1.0] {
                let mut u = centre;
                u[i] = (u[i] + sign * step[i]).clamp(lo[i], hi[i]);
                let (u, j) = objective(u);
                best.offer(u, j, &anchor);
            }
        }
        step *= 0.5;
    }
    if !best.j.is_finite() {
        return Exploration {
            u: anchor,
            objective: f64::NAN,
            objective_anchor,
        };
    }
    Exploration {
        u: best.u,
        objective: best.j,
        objective_anchor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};
    use rand::SeedableRng;

    #[test]
    fn finds_the_extremes_of_a_smooth_function() {
        let cfg = ExploreConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let lo = Vector2::new(-10.0, -10.0);
        let hi = Vector2::new(10.0, 10.0);
        let target = Vector2::new(3.3, -7.1);
        let f = |u: &Vector2<f64>| -(u - target).norm_squared();
        let inf = f64::INFINITY;
        let u = optimize(&cfg, &mut rng, true, &lo, &hi, &Vector2::zeros(), inf, f).u;
        assert!((u - target).norm() < 0.7, "{u}");
        let u = optimize(&cfg, &mut rng, false, &lo, &hi, &Vector2::zeros(), inf, f).u;
        // The minimum of -|u - t|^2 on the box is the corner farthest from t.
        assert!((u - Vector2::new(-10.0, 10.0)).norm() < 1e-12, "{u}");
    }

    #[test]
    fn ties_go_to_the_anchor_and_results_are_deterministic() {
        let cfg = ExploreConfig::default();
        let lo = Vector3::from_element(-1.0);
        let hi = Vector3::from_element(1.0);
        let anchor = Vector3::new(0.2, -0.4, 5.0); // clamped to (0.2, -0.4, 1)
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let inf = f64::INFINITY;
        let e = optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, inf, |_| 4.0);
        assert_eq!(e.u, Vector3::new(0.2, -0.4, 1.0));
        assert_eq!((e.objective, e.objective_anchor), (4.0, 4.0));
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, inf, |u| {
                (3.0 * u[0]).sin() + u[1] * u[2]
            })
            .u
        };
        assert_eq!(run(3), run(3));
    }

    /// In the trust region the answer stays within the ball and the box, reaches the ball's
    /// boundary towards the unconstrained optimum, and radius 0 returns the anchor.
    #[test]
    fn the_trust_region_bounds_the_deviation_from_the_anchor() {
        let cfg = ExploreConfig::default();
        let lo = Vector2::new(-10.0, -10.0);
        let hi = Vector2::new(10.0, 1.0);
        let anchor = Vector2::new(4.0, 0.0);
        let target = Vector2::new(-8.0, 9.0);
        let f = |u: &Vector2<f64>| -(u - target).norm_squared();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let e = optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, 2.0, f);
        assert!(
            (e.u - anchor).norm() <= 2.0 + 1e-12 && e.u[1] <= 1.0,
            "{}",
            e.u
        );
        // Unconstrained by the ball the optimum would be far away: the answer is on the
        // boundary of box and ball, and better than the anchor.
        assert!((e.u - anchor).norm() > 1.9 && e.objective > e.objective_anchor);
        assert_eq!(e.objective_anchor, f(&anchor));
        let e = optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, 0.0, f);
        assert_eq!(e.u, anchor);
        // Without the ball the same search leaves it.
        let e = optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, f64::INFINITY, f);
        assert!((e.u - anchor).norm() > 5.0);
    }

    #[test]
    fn risk_neutral_by_hand() {
        let u = risk_neutral::<2, 4>(
            &nalgebra::Vector4::new(1.0, 2.0, 0.5, 0.0),
            &Vector2::new(0.0, 0.0),
            1.5,
            1.7,
        );
        assert!((u - Vector2::new(-1.5 - 0.85, -3.0)).norm() < 1e-12);
        // Towards a goal elsewhere: -k_p (x_R - g) - k_v v_R.
        let u = risk_neutral::<2, 4>(
            &nalgebra::Vector4::new(1.0, 2.0, 0.5, -1.0),
            &Vector2::new(3.0, -1.0),
            1.5,
            1.7,
        );
        assert!(
            (u - Vector2::new(3.0 - 0.85, -4.5 + 1.7)).norm() < 1e-12,
            "{u}"
        );
    }

    fn search(grid: usize, samples: usize, refine: usize) -> ExploreConfig {
        ExploreConfig {
            grid,
            samples,
            refine,
            ..ExploreConfig::default()
        }
    }

    /// The default search maximising `f` over [-1, 1]^2 from the anchor 0, no ball.
    fn maximise_in_unit_box(seed: u64, f: impl FnMut(&Vector2<f64>) -> f64) -> Exploration<2> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (lo, hi) = (Vector2::from_element(-1.0), Vector2::from_element(1.0));
        let cfg = ExploreConfig::default();
        optimize(
            &cfg,
            &mut rng,
            true,
            &lo,
            &hi,
            &Vector2::zeros(),
            f64::INFINITY,
            f,
        )
    }

    /// A tie is a relative difference below TIE_TOL: J rising by 2.5e-13 of itself away from
    /// the anchor is a tie (the anchor stays), by 2.5e-11 it is not.
    #[test]
    fn a_tie_is_relative_to_the_objective() {
        for (rise, tie) in [(1e-12, true), (1e-10, false)] {
            let e = maximise_in_unit_box(4, |u| 4.0 + rise * u.norm_squared() / 2.0);
            assert_eq!(e.u == Vector2::zeros(), tie, "rise {rise}: {}", e.u);
        }
    }

    /// On a plateau of maxima that misses the anchor, the answer is the plateau's point
    /// nearest the anchor, whatever point of it the search met first.
    #[test]
    fn on_a_plateau_the_nearest_point_wins() {
        let e = maximise_in_unit_box(5, |u| u[0].min(0.5));
        assert_eq!(e.objective, 0.5);
        assert_eq!(e.u, Vector2::new(0.5, 0.0), "the grid has (0.5, 0)");
    }

    /// Candidates outside the ball are pulled radially onto it: maximising u_x + u_y in the
    /// ball of radius 1 around 0 ends exactly at (1, 1) / sqrt(2), the image of the corner
    /// (1, 1) of the search box (the box is cut at -0.2 so that no other candidate's image
    /// is that point).
    #[test]
    fn candidates_outside_the_ball_land_on_it_radially() {
        let lo = Vector2::new(-0.2, -0.2);
        let hi = Vector2::new(5.0, 5.0);
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let f = |u: &Vector2<f64>| u[0] + u[1];
        let e = optimize(
            &ExploreConfig::default(),
            &mut rng,
            true,
            &lo,
            &hi,
            &Vector2::zeros(),
            1.0,
            f,
        );
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((e.u - Vector2::new(h, h)).norm() < 1e-15, "{}", e.u);
    }

    /// The search as documented, candidate by candidate: the anchor, the grid^D points from
    /// lo to hi, the random samples inside the box, then pattern search from the best point
    /// with steps of half the grid spacing, halving each round.
    /// A candidate met again (grid points the ball maps to one point, refinement at the box's
    /// edge) takes its J again instead of a second evaluation; the search decides as before.
    #[test]
    fn a_candidate_met_again_is_not_evaluated_again() {
        let (lo, hi) = (Vector2::new(-2.0, -2.0), Vector2::new(2.0, 2.0));
        let f = |u: &Vector2<f64>| -(u - Vector2::new(3.0, 0.4)).norm_squared();
        let mut seen: Vec<Vector2<f64>> = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let e = optimize(
            &search(5, 8, 6),
            &mut rng,
            true,
            &lo,
            &hi,
            &Vector2::new(1.5, 0.0),
            0.4,
            |u| {
                seen.push(*u);
                f(u)
            },
        );
        for (i, u) in seen.iter().enumerate() {
            assert!(!seen[..i].contains(u), "{u} evaluated twice");
        }
        // 1 + 25 + 8 + 2 * 2 * 6 candidates, some of them the same point.
        assert!(
            seen.len() < 58,
            "{} evaluations: the ball merged none",
            seen.len()
        );
        // The best of the distinct candidates, as the search without the memory finds it.
        let best = seen
            .iter()
            .copied()
            .max_by(|a, b| f(a).total_cmp(&f(b)))
            .unwrap();
        assert_eq!(e.u, best);
        assert_eq!(e.objective, f(&best));
    }

    #[test]
    fn the_search_visits_the_anchor_the_grid_the_samples_and_the_pattern() {
        let lo = Vector2::new(0.0, -4.0);
        let hi = Vector2::new(8.0, 4.0);
        let target = Vector2::new(6.0, 2.0); // a grid point: the pattern starts there
        let mut seen = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let cfg = search(5, 50, 2);
        let e = optimize(
            &cfg,
            &mut rng,
            true,
            &lo,
            &hi,
            &Vector2::new(1.0, 1.0),
            f64::INFINITY,
            |u| {
                seen.push(*u);
                -(u - target).norm_squared()
            },
        );
        assert_eq!(e.u, target);
        assert_eq!(seen.len(), 1 + 25 + 50 + 2 * 4);
        assert_eq!(seen[0], Vector2::new(1.0, 1.0));
        // The grid: spacing (hi - lo) / (grid - 1), corners included.
        for (idx, u) in seen[1..26].iter().enumerate() {
            let want = Vector2::new(2.0 * (idx % 5) as f64, -4.0 + 2.0 * (idx / 5) as f64);
            assert_eq!(*u, want, "grid point {idx}");
        }
        // The samples: inside the box, spread over it.
        let samples = &seen[26..76];
        for j in 0..2 {
            let (mn, mx) = samples
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                    (a.min(u[j]), b.max(u[j]))
                });
            assert!(mn >= lo[j] && mx <= hi[j], "axis {j}: [{mn}, {mx}]");
            assert!(mx - mn > 0.8 * (hi[j] - lo[j]), "axis {j}: [{mn}, {mx}]");
        }
        // The pattern: +-1 (half the spacing of 2) around the best, then +-0.5.
        let pattern: Vec<_> = seen[76..].to_vec();
        let around = |step: f64| {
            vec![
                target - Vector2::new(step, 0.0),
                target + Vector2::new(step, 0.0),
                target - Vector2::new(0.0, step),
                target + Vector2::new(0.0, step),
            ]
        };
        assert_eq!(pattern[..4], around(1.0)[..]);
        assert_eq!(pattern[4..], around(0.5)[..]);
    }
}
