//! The exploring step's candidates through an affine map of their regressors: the network
//! model's fast path (docs/design.md, "The network model's exploring step").
//!
//! The candidate controls of one step differ only in the robot's next state, and the network
//! features are exactly affine in it on the anchor's activation region (`nn::local`):
//! varphi(u) = c + L dx, dx the offset of the robot columns from the anchor's. So the
//! products every objective needs, f varphi and M varphi, are f c + (f L) dx and
//! M c + (M L) dx: P x K products per candidate (K = 4 robot columns) after P x P x K once per
//! step, instead of two P x P products. Candidates outside the region take the P x P
//! products (`NextStep::products`); the objectives are the same functions of the products
//! either way.

// Products take their operands by reference (a fixed-size matrix by value is copied first),
// as in `rls`.
#![allow(clippy::op_ref)]

use super::rls::{CandidateProducts, NextStep, RlsParams, SquaredEntries};
use crate::wide::wide_kernel;
use nalgebra::{SMatrix, SVector};

/// varphi = c + L dx on the anchor's activation region, for the anchor numbered `anchor`
/// (`nn::LocalAffine::anchor`): the offsets of that anchor's candidates only.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateMap<const K: usize, const P: usize> {
    /// varphi at the anchor.
    pub c: SVector<f64, P>,
    /// d varphi / d x_c on the region (zero rows for the inactive units and the bias).
    pub l: SMatrix<f64, P, K>,
    /// Which anchor.
    pub anchor: u64,
}

/// One person's products of the step's statistics with a `CandidateMap` (f, M = A and
/// A + Q times c and L), and the entrywise squares of A + Q that the expanded Frobenius norm
/// takes (`NextStep::frobenius_after_expanded`).
/// Preallocated (`new`), rebuilt in place every step (`build`).
#[derive(Clone, Debug)]
pub struct AffineCandidates<const K: usize, const P: usize> {
    anchor: Option<u64>,
    fc: SVector<f64, P>,
    fl: SMatrix<f64, P, K>,
    mc: SVector<f64, P>,
    ml: SMatrix<f64, P, K>,
    ahat_fc: SVector<f64, P>,
    ahat_fl: SMatrix<f64, P, K>,
    sums: SquaredEntries<P>,
}

impl<const K: usize, const P: usize> Default for AffineCandidates<K, P> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize, const P: usize> AffineCandidates<K, P> {
    /// Empty: not `live` until built.
    pub fn new() -> Self {
        AffineCandidates {
            anchor: None,
            fc: SVector::zeros(),
            fl: SMatrix::zeros(),
            mc: SVector::zeros(),
            ml: SMatrix::zeros(),
            ahat_fc: SVector::zeros(),
            ahat_fl: SMatrix::zeros(),
            sums: SquaredEntries::default(),
        }
    }

    wide_kernel! {
        /// The products for `next` (the statistics Sigma_theta(k+1)) and `map`; under the bounded
        /// drift with B = 0 only (`NextStep::b_is_zero`: the expanded norm's case), else empty.
        pub fn build(&mut self, next: &NextStep<P>, map: &CandidateMap<K, P>, params: &RlsParams<P>)
            = build_wide / build_portable;
    }

    #[inline(always)]
    fn build_portable(
        &mut self,
        next: &NextStep<P>,
        map: &CandidateMap<K, P>,
        params: &RlsParams<P>,
    ) {
        if !next.b_is_zero() || params.drift != crate::config::Drift::Bounded {
            self.anchor = None;
            return;
        }
        let (f, m) = (&next.cov.f, next.m());
        self.fc = f * &map.c;
        self.mc = m * &map.c;
        // f L and M L from L's non-zero rows only (the active units: about half).
        self.fl.fill(0.0);
        self.ml.fill(0.0);
        let (f_cols, m_cols) = (f.as_slice(), m.as_slice());
        for i in (0..P).filter(|&i| map.l.row(i).iter().any(|x| *x != 0.0)) {
            let fi: &[f64; P] = f_cols[i * P..][..P].try_into().expect("a column");
            let mi: &[f64; P] = m_cols[i * P..][..P].try_into().expect("a column");
            for c in 0..K {
                let l = map.l[(i, c)];
                let fl: &mut [f64; P] = (&mut self.fl.as_mut_slice()[c * P..][..P])
                    .try_into()
                    .expect("a column");
                for r in 0..P {
                    fl[r] += l * fi[r];
                }
                let ml: &mut [f64; P] = (&mut self.ml.as_mut_slice()[c * P..][..P])
                    .try_into()
                    .expect("a column");
                for r in 0..P {
                    ml[r] += l * mi[r];
                }
            }
        }
        let q = params.d_theta.component_mul(&params.d_theta);
        self.ahat_fc = m * &self.fc + q.component_mul(&self.fc);
        self.ahat_fl = m * &self.fl;
        for c in 0..K {
            for i in 0..P {
                self.ahat_fl[(i, c)] += q[i] * self.fl[(i, c)];
            }
        }
        next.squared_entries(params, &mut self.sums);
        self.anchor = Some(map.anchor);
    }

    /// Forgets the products (no map this step).
    pub fn clear(&mut self) {
        self.anchor = None;
    }

    /// Whether the products are of this step (`build` found the expanded norm's case).
    pub fn is_live(&self) -> bool {
        self.anchor.is_some()
    }

    /// (A + Q) o (A + Q) and its sums.
    pub fn sums(&self) -> &SquaredEntries<P> {
        &self.sums
    }

    wide_kernel! {
        /// The candidate's products: from the map when `offset` is of this map's anchor, else
        /// by the P x P products.
        pub fn products(
            &self,
            next: &NextStep<P>,
            phi: &SVector<f64, P>,
            offset: Option<(u64,
            SVector<f64, K>)>,
        ) -> CandidateProducts<P> = products_wide / products_portable;
    }

    #[inline(always)]
    fn products_portable(
        &self,
        next: &NextStep<P>,
        phi: &SVector<f64, P>,
        offset: Option<(u64, SVector<f64, K>)>,
    ) -> CandidateProducts<P> {
        match offset {
            Some((anchor, dx)) if Some(anchor) == self.anchor => CandidateProducts {
                phi: *phi,
                fphi: self.fc + &self.fl * dx,
                m_phi: self.mc + &self.ml * dx,
                ahat_fphi: Some(self.ahat_fc + &self.ahat_fl * dx),
            },
            _ => next.products(phi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, CovNorm, HumanModelKind};
    use crate::estimate::network::default_weights;
    use crate::estimate::{EvaluationPoint, HumanModel};
    use crate::nn::LAST_HIDDEN;
    use crate::test_support::lcg;
    use nalgebra::{Vector2, Vector4};

    const P: usize = LAST_HIDDEN + 1;

    /// The network model after `k` steps of a person walking past the robot, with the
    /// statistics of its next step.
    fn walked(k: usize) -> (HumanModel<2, 4, P>, NextStep<P>, Vector4<f64>) {
        let config = Config {
            model: HumanModelKind::Mlp,
            ..Config::default()
        };
        let weights = default_weights().unwrap();
        let mut m = HumanModel::<2, 4, P>::prior(&config, Some(&weights)).unwrap();
        let goal = Vector2::new(4.0, 1.0);
        let at = |j: usize| {
            let t = 0.1 * j as f64;
            (
                Vector4::new(0.8 * t, 0.1 + 0.05 * t.sin(), 0.8, 0.05 * t.cos()),
                Vector4::new(2.0 - 0.3 * t, 1.5, -0.3, 0.0),
            )
        };
        let mut prev = None;
        for j in 0..=k {
            let (xh, xr) = at(j);
            if let Some((phi, x_prev)) = prev {
                m.update(&phi, &x_prev, &xh);
            }
            prev = Some((m.regressor(&xh, &xr, &goal), xh));
        }
        let (phi, x_now) = prev.unwrap();
        let mut next = NextStep::new(m.cov.clone());
        next.set_after(&m.cov, &phi, &m.params);
        (m, next, x_now + Vector4::new(0.08, 0.0, 0.0, 0.0))
    }

    /// With the map's products every objective is the one of today's products (two P x P
    /// products per candidate, and for the norm the entrywise sum of the update) to 1e-12,
    /// and the best of a step's candidates is the same one: the fast path keeps today's
    /// optimum. Offsets of another anchor are not taken from the map.
    #[test]
    fn the_maps_objectives_are_todays_and_pick_the_same_candidate() {
        let goal = Vector2::new(4.0, 1.0);
        let (mut seed, mut from_map) = (31u64, 0);
        for k in [3, 40, 150] {
            let (mut m, next, predicted) = walked(k);
            let x_r = Vector4::new(2.0 - 0.03 * k as f64, 1.5, -0.3, 0.0);
            let robot = |u: Vector2<f64>| {
                Vector4::new(
                    x_r[0] + 0.005 * u[0],
                    x_r[1] + 0.005 * u[1],
                    x_r[2] + 0.1 * u[0],
                    x_r[3] + 0.1 * u[1],
                )
            };
            let map = m
                .candidate_map(&predicted, &robot(Vector2::zeros()), &goal)
                .unwrap();
            let mut fast = AffineCandidates::<4, P>::new();
            fast.build(&next, &map, &m.params);
            assert!(fast.is_live(), "the bounded drift keeps B = 0");
            let future = [next.evaluation_point(&map.c)];
            let (mut best_fast, mut best_today) = ((f64::MIN, 0), (f64::MIN, 0));
            let mut values = Vec::new();
            for idx in 0..200 {
                let u = Vector2::new(lcg(&mut seed), lcg(&mut seed)) * 2.0;
                let (phi, offset) = m.candidate_regressor_on_map(&predicted, &robot(u), &goal);
                from_map += offset.is_some() as usize;
                let c = fast.products(&next, &phi, offset);
                let today = next.products(&phi);
                for (x, y) in [(c.fphi, today.fphi), (c.m_phi, today.m_phi)] {
                    assert!((x - y).norm() <= 1e-12 * y.norm());
                }
                let j_fast = next.frobenius_after_expanded(&c, fast.sums(), &m.params);
                let j_today = next.norm_after(&phi, &m.params, CovNorm::Frobenius);
                assert!(
                    (j_fast - j_today).abs() <= 1e-12 * j_today,
                    "{j_fast} vs {j_today}"
                );
                let ig = next.information_after_products(&c, &m.params);
                let ig_today = next.information_after(&phi, &m.params);
                assert!((ig - ig_today).abs() <= 1e-12 * ig_today);
                let pv = next.variance_reduction_products(&c, &m.params, &future);
                let pv_today = next.variance_reduction_after(&phi, &m.params, &future);
                assert!((pv - pv_today).abs() <= 1e-12 * pv_today.abs().max(1e-30));
                if j_fast > best_fast.0 {
                    best_fast = (j_fast, idx);
                }
                if j_today > best_today.0 {
                    best_today = (j_today, idx);
                }
                values.push(j_today);
            }
            // The same best unless the runner-up is within rounding of it.
            if best_fast.1 != best_today.1 {
                let gap = (values[best_fast.1] - values[best_today.1]).abs();
                assert!(
                    gap <= 1e-12 * best_today.0,
                    "step {k}: a different best by {gap}"
                );
            }
            // Another anchor's offsets: today's products, exactly.
            let phi = map.c;
            let stale = Some((map.anchor + 1, SVector::<f64, 4>::zeros()));
            assert_eq!(fast.products(&next, &phi, stale), next.products(&phi));
            let _ = EvaluationPoint::<P>::default();
        }
        assert!(from_map > 300, "{from_map} of 600 candidates from the map");
    }
}
