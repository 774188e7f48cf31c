//! Size of the safe 1-step reachable set (paper Section IX-B): the D-dimensional volume of
//! {f_R(x0) + g_R u : u in U_S}, U_S = {|u_i| <= u_max, L_k u <= S_k}. The image of a polytope
//! under the affine map u -> f + g u has volume vol(U_S) sqrt(det(g^T g)); vol(U_S) is exact
//! (polygon clipping in 2D, the box-halfspace formula for one constraint in any dimension).

use crate::safety::index::Halfspace;
use nalgebra::{SMatrix, SVector};

/// Most cuts `polygon_area` takes (each adds at most one vertex to the convex polygon).
const MAX_CUTS: usize = 64;

/// Area of the box [lo, hi] (2D) cut by the halfspaces a.u <= b, by Sutherland-Hodgman
/// clipping in two stack buffers (no allocation); cuts past `MAX_CUTS` are ignored.
fn polygon_area(lo: [f64; 2], hi: [f64; 2], cuts: impl Iterator<Item = ([f64; 2], f64)>) -> f64 {
    const CAP: usize = 4 + MAX_CUTS;
    let mut a_buf = [[0.0; 2]; CAP];
    let mut b_buf = [[0.0; 2]; CAP];
    a_buf[..4].copy_from_slice(&[
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ]);
    let (mut poly, mut next) = (&mut a_buf, &mut b_buf);
    let mut len = 4;
    for (a, b) in cuts.take(MAX_CUTS) {
        let val = |p: &[f64; 2]| a[0] * p[0] + a[1] * p[1] - b;
        let mut out = 0;
        for i in 0..len {
            let p = poly[i];
            let q = poly[(i + 1) % len];
            let (vp, vq) = (val(&p), val(&q));
            if vp <= 0.0 && out < CAP {
                next[out] = p;
                out += 1;
            }
            if (vp <= 0.0) != (vq <= 0.0) && out < CAP {
                let t = vp / (vp - vq);
                next[out] = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                out += 1;
            }
        }
        std::mem::swap(&mut poly, &mut next);
        len = out;
        if len == 0 {
            return 0.0;
        }
    }
    let mut s = 0.0;
    for i in 0..len {
        let p = poly[i];
        let q = poly[(i + 1) % len];
        s += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * s.abs()
}

/// Volume of {z in box [lo, hi]^D : a.z <= b} (exact inclusion-exclusion formula).
fn box_halfspace_volume<const D: usize>(
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
    a: &SVector<f64, D>,
    b: f64,
) -> f64 {
    // Map to the unit cube and flip axes so every coefficient is >= 0.
    let mut width = 1.0;
    assert!(D <= 8, "box_halfspace_volume supports D <= 8");
    // Nonzero coefficients (no allocation on the per-step path).
    let mut c = [0.0f64; 8];
    let mut k = 0;
    let mut rhs = b - a.dot(lo);
    let scale = (0..D)
        .map(|i| (a[i] * (hi[i] - lo[i])).abs())
        .fold(0.0, f64::max);
    for i in 0..D {
        let w = hi[i] - lo[i];
        width *= w;
        let ci = a[i] * w;
        if ci.abs() <= 1e-12 * scale {
            continue;
        }
        if ci < 0.0 {
            rhs -= ci;
        }
        c[k] = ci.abs();
        k += 1;
    }
    let c = &c[..k];
    if k == 0 {
        return if rhs >= 0.0 { width } else { 0.0 };
    }
    let total: f64 = c.iter().sum();
    if rhs >= total {
        return width;
    }
    if rhs <= 0.0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for subset in 0u32..(1 << k) {
        let mut shift = 0.0;
        for (i, ci) in c.iter().enumerate() {
            if subset & (1 << i) != 0 {
                shift += ci;
            }
        }
        let t = rhs - shift;
        if t > 0.0 {
            let sign = if subset.count_ones() % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            sum += sign * t.powi(k as i32);
        }
    }
    let fact: f64 = (1..=k).map(|i| i as f64).product();
    let prod: f64 = c.iter().product();
    width * (sum / (fact * prod)).clamp(0.0, 1.0)
}

/// vol{u in [-u_max, u_max]^D : L_k u <= S_k for all k}; exact for D = 2 or one finite
/// constraint, a 48^D-point midpoint estimate otherwise (several humans in 3D).
pub fn safe_control_volume<const D: usize>(u_max: f64, constraints: &[Halfspace<D>]) -> f64 {
    let lo = SVector::<f64, D>::from_element(-u_max);
    let hi = SVector::<f64, D>::from_element(u_max);
    let mut finite = constraints.iter().filter(|c| c.s.is_finite());
    let count = finite.clone().count();
    match (D, count) {
        (_, 0) => (2.0 * u_max).powi(D as i32),
        (_, 1) => {
            let c = finite.next().expect("one finite constraint");
            box_halfspace_volume(&lo, &hi, &c.l, c.s)
        }
        (2, _) => polygon_area(
            [-u_max, -u_max],
            [u_max, u_max],
            finite.map(|c| ([c.l[0], c.l[1]], c.s)),
        ),
        _ => {
            let n = 48usize;
            let cell = 2.0 * u_max / n as f64;
            let mut inside = 0usize;
            let total = n.pow(D as u32);
            for idx in 0..total {
                let mut rest = idx;
                let u = SVector::<f64, D>::from_fn(|_, _| {
                    let i = rest % n;
                    rest /= n;
                    -u_max + (i as f64 + 0.5) * cell
                });
                if finite.clone().all(|c| c.l.dot(&u) <= c.s) {
                    inside += 1;
                }
            }
            (2.0 * u_max).powi(D as i32) * inside as f64 / total as f64
        }
    }
}

/// sqrt(det(g^T g)): how the affine map u -> f + g u scales D-dimensional volumes.
pub fn volume_factor<const D: usize, const N: usize>(input_matrix: &SMatrix<f64, N, D>) -> f64 {
    let gram = input_matrix.transpose() * input_matrix;
    let dense = nalgebra::DMatrix::from_iterator(D, D, gram.iter().copied());
    dense.determinant().max(0.0).sqrt()
}

/// The reachable-set size vol(U_S) sqrt(det(g^T g)), given `volume_factor` of g.
pub fn reachable_set_size<const D: usize>(
    volume_factor: f64,
    u_max: f64,
    constraints: &[Halfspace<D>],
) -> f64 {
    safe_control_volume(u_max, constraints) * volume_factor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;
    use nalgebra::{Vector2, Vector3};

    fn monte_carlo<const D: usize>(
        u_max: f64,
        cs: &[Halfspace<D>],
        n: usize,
        seed: &mut u64,
    ) -> f64 {
        let mut inside = 0;
        for _ in 0..n {
            let u = SVector::<f64, D>::from_fn(|_, _| lcg(seed) * u_max);
            if cs.iter().all(|c| c.l.dot(&u) <= c.s) {
                inside += 1;
            }
        }
        (2.0 * u_max).powi(D as i32) * inside as f64 / n as f64
    }

    #[test]
    fn by_hand() {
        // Half of the square: u_x <= 0.
        let h = Halfspace {
            l: Vector2::new(1.0, 0.0),
            s: 0.0,
        };
        assert!((safe_control_volume(1.0, &[h]) - 2.0).abs() < 1e-12);
        // Triangle corner: u_x + u_y <= -1 in [-1,1]^2 has area 1/2.
        let h = Halfspace {
            l: Vector2::new(1.0, 1.0),
            s: -1.0,
        };
        assert!((safe_control_volume(1.0, &[h]) - 0.5).abs() < 1e-12);
        // Two cuts in 2D through clipping: quarter of the square.
        let h1 = Halfspace {
            l: Vector2::new(1.0, 0.0),
            s: 0.0,
        };
        let h2 = Halfspace {
            l: Vector2::new(0.0, 1.0),
            s: 0.0,
        };
        assert!((safe_control_volume(1.0, &[h1, h2]) - 1.0).abs() < 1e-12);
        // No constraint: the full box; S = inf is no constraint.
        let free = Halfspace {
            l: Vector3::new(1.0, 2.0, 3.0),
            s: f64::INFINITY,
        };
        assert!((safe_control_volume(1.0, &[free]) - 8.0).abs() < 1e-12);
    }

    #[test]
    fn exact_volumes_match_monte_carlo() {
        let mut seed = 5u64;
        for _ in 0..20 {
            let c2 = [Halfspace {
                l: Vector2::new(lcg(&mut seed), lcg(&mut seed)),
                s: lcg(&mut seed) * 5.0,
            }];
            let exact = safe_control_volume(4.0, &c2);
            let mc = monte_carlo(4.0, &c2, 200_000, &mut seed);
            assert!((exact - mc).abs() < 0.02 * 64.0, "2D: {exact} vs {mc}");
            let c3 = [Halfspace {
                l: Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)),
                s: lcg(&mut seed) * 3.0,
            }];
            let exact = safe_control_volume(2.0, &c3);
            let mc = monte_carlo(2.0, &c3, 200_000, &mut seed);
            assert!((exact - mc).abs() < 0.02 * 64.0, "3D: {exact} vs {mc}");
            // Several cuts in 2D (clipping) against Monte Carlo.
            let many: Vec<_> = (0..3)
                .map(|_| Halfspace {
                    l: Vector2::new(lcg(&mut seed), lcg(&mut seed)),
                    s: lcg(&mut seed).abs() * 3.0,
                })
                .collect();
            let exact = safe_control_volume(4.0, &many);
            let mc = monte_carlo(4.0, &many, 200_000, &mut seed);
            assert!((exact - mc).abs() < 0.02 * 64.0, "2D many: {exact} vs {mc}");
        }
    }

    #[test]
    fn affine_image_scales_by_the_gram_determinant() {
        let g = crate::dynamics::DoubleIntegrator::<2, 4>::new(0.1).input_matrix();
        let v = reachable_set_size::<2>(volume_factor(&g), 1.0, &[]);
        // det(g^T g) = (0.005^2 + 0.1^2)^2.
        let expect = 4.0 * (0.005f64 * 0.005 + 0.01);
        assert!((v - expect).abs() < 1e-12);
    }

    /// A coefficient below 1e-12 of the largest (after scaling to the box) is dropped: the
    /// inclusion-exclusion formula divides by the product of the coefficients and would lose
    /// the answer to cancellation. A cut tilted by 1e-14 still halves the square exactly.
    #[test]
    fn a_negligible_coefficient_is_dropped_not_divided_by() {
        let h = Halfspace {
            l: Vector2::new(1.0, 1e-14),
            s: 0.0,
        };
        let v = safe_control_volume(1.0, &[h]);
        assert!((v - 2.0).abs() < 1e-12, "{v}");
        // At half the threshold (1e-12 of the largest scaled coefficient) it is dropped too.
        let h = Halfspace {
            l: Vector2::new(1.0, 5e-13),
            s: 0.0,
        };
        let v = safe_control_volume(1.0, &[h]);
        assert!((v - 2.0).abs() < 1e-11, "{v}");
        // Tilted by 1e-6 the coefficient counts, and the area is still half the square.
        let h = Halfspace {
            l: Vector2::new(1.0, 1e-6),
            s: 0.0,
        };
        let v = safe_control_volume(1.0, &[h]);
        assert!((v - 2.0).abs() < 1e-9, "{v}");
        // No coefficient left at all: 0.u <= s holds everywhere for s >= 0, nowhere for s < 0.
        for (s, want) in [(0.5, 4.0), (0.0, 4.0), (-0.5, 0.0)] {
            let h = Halfspace {
                l: Vector2::zeros(),
                s,
            };
            assert_eq!(safe_control_volume(1.0, &[h]), want, "s = {s}");
        }
    }

    /// Several cuts in 3-D: the 48^3-point midpoint estimate. Through the centre and along
    /// the axes it is exact (u_x <= 0 and u_y <= 0: a quarter of the cube), and a tilted pair
    /// agrees with Monte Carlo.
    #[test]
    fn several_cuts_in_three_dimensions_by_the_midpoint_grid() {
        let cut = |l: Vector3<f64>, s: f64| Halfspace { l, s };
        let quarter = [cut(Vector3::x(), 0.0), cut(Vector3::y(), 0.0)];
        assert_eq!(safe_control_volume(1.5, &quarter), 6.75);
        let tilted = [
            cut(Vector3::new(1.0, 0.5, -0.3), 0.4),
            cut(Vector3::new(-0.2, 1.0, 0.7), -0.1),
        ];
        let mut seed = 8u64;
        let mc = monte_carlo(2.0, &tilted, 200_000, &mut seed);
        let grid = safe_control_volume(2.0, &tilted);
        assert!(
            (grid - mc).abs() < 0.02 * 64.0 && grid > 5.0 && grid < 59.0,
            "{grid} vs {mc}"
        );
    }

    /// Each case takes its exact formula, not the grid: cuts off the grid's cell centres
    /// (u_x <= 0.3 in [-1, 1]^D) give 1.3 / 2 of the box exactly, which 48 cells per axis
    /// cannot (31 / 48); no cut gives (2 u_max)^D.
    #[test]
    fn each_case_is_exact_where_a_formula_exists() {
        let cut = |i: usize, s: f64| Halfspace {
            l: SVector::<f64, 3>::from_fn(|j, _| (i == j) as u8 as f64),
            s,
        };
        // One cut in 3-D: the box-halfspace formula.
        let v = safe_control_volume(1.0, &[cut(0, 0.3)]);
        assert!((v - 8.0 * 0.65).abs() < 1e-12, "{v}");
        // Two cuts in 2-D: polygon clipping.
        let cut2 = |i: usize, s: f64| Halfspace {
            l: SVector::<f64, 2>::from_fn(|j, _| (i == j) as u8 as f64),
            s,
        };
        let v = safe_control_volume(1.0, &[cut2(0, 0.3), cut2(1, 0.3)]);
        assert!((v - 1.69).abs() < 1e-12, "{v}");
        // None: the box, of side 2 u_max.
        assert_eq!(safe_control_volume::<3>(2.0, &[]), 64.0);
        assert_eq!(safe_control_volume::<2>(2.0, &[]), 16.0);
    }
}
