//! The network near one input as an affine map of a few of its input columns: the candidate
//! fast path of exploration with the network human model.
//!
//! A ReLU network is affine on each activation region. While no unit of the three hidden
//! layers changes sign, the pre-activations are exactly
//!   z_l(x) = z_l(x0) + M_l (x_c - x0_c),  M_1 = W_1[:, c],  M_l = W_l D_{l-1} M_{l-1},
//! with D_l the anchor's 0/1 activation pattern of layer l and c the columns that move (the
//! robot's next state in the input window: every candidate control of one step changes only
//! those). So a candidate costs (w1 + w2 + 32) |c| multiply-adds and three sign tests instead
//! of a forward pass, and is evaluated exactly, not approximated: when a unit would change
//! sign the candidate is reported as outside the region and the caller evaluates it in full.
//! On the bench's scene about 80% of an exploring step's candidates share the anchor's region.

use super::mlp::{Mlp, LAST_HIDDEN};
use crate::wide::wide_kernel;
use std::ops::Range;

/// What the map knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Nothing: the next input is an anchor.
    Empty,
    /// The anchor's input and pre-activations.
    Anchored,
    /// Also the slopes M_l (built at the second input near the anchor: a caller who asks once
    /// pays nothing for them).
    Linear,
}

/// The affine map of `Mlp::last_hidden` around an anchor input, in the columns `cols`.
/// Preallocated: nothing allocates after `new`.
#[derive(Clone, Debug)]
pub struct LocalAffine {
    cols: Range<usize>,
    /// The anchor's input.
    input: Vec<f64>,
    /// The anchor's pre-activations of the three hidden layers.
    z: [Vec<f64>; 3],
    /// Post-activations of the first two layers of the last forward pass (scratch).
    h: [Vec<f64>; 2],
    /// Pre-activations of a forward pass outside the region (scratch, the widest layer).
    spare: Vec<f64>,
    /// M_l, column-major (column c, the slope in input column c, is contiguous: the candidate's
    /// pre-activation is |cols| vectorised axpys, as `Mlp`'s layers are evaluated).
    m: [Vec<f64>; 3],
    /// x_c - x0_c of the candidate.
    dx: Vec<f64>,
    /// For the first two layers: the units in increasing order of their reach
    /// |z_l(x0)_i| / sum_c |M_l[i, c]|, and those reaches. A unit whose reach exceeds
    /// max_c |dx_c| cannot change sign, so a candidate tests only the units below it.
    order: [Vec<usize>; 2],
    reach: [Vec<f64>; 2],
    /// A candidate's input (the anchor's outside the columns), for `last_hidden_moved`'s
    /// forward pass outside the region.
    moved: Vec<f64>,
    state: State,
    /// Counts the anchors: products made from one anchor's slopes (`slopes`) are valid for
    /// the offsets of that anchor only.
    anchor: u64,
}

impl LocalAffine {
    /// An empty map of `mlp` in the input columns `cols`.
    pub fn new(mlp: &Mlp, cols: Range<usize>) -> Self {
        assert!(
            cols.start <= cols.end && cols.end <= mlp.input_len(),
            "LocalAffine::new: columns {cols:?} out of 0..{}",
            mlp.input_len()
        );
        let [w1, w2, w3] = mlp.widths();
        let k = cols.len();
        LocalAffine {
            input: vec![0.0; mlp.input_len()],
            z: [vec![0.0; w1], vec![0.0; w2], vec![0.0; w3]],
            h: [vec![0.0; w1], vec![0.0; w2]],
            spare: vec![0.0; w1.max(w2).max(w3)],
            m: [vec![0.0; w1 * k], vec![0.0; w2 * k], vec![0.0; w3 * k]],
            dx: vec![0.0; k],
            moved: vec![0.0; mlp.input_len()],
            order: [(0..w1).collect(), (0..w2).collect()],
            reach: [vec![0.0; w1], vec![0.0; w2]],
            cols,
            state: State::Empty,
            anchor: 0,
        }
    }

    /// Forgets the anchor (the next input becomes one).
    pub fn clear(&mut self) {
        self.state = State::Empty;
    }

    /// varphi = `Mlp::last_hidden(input)` into `out`: from the map when `input` differs from
    /// the anchor's in the columns only and lies in its activation region (then true), else by
    /// a forward pass, which makes `input` the new anchor when it differs elsewhere.
    pub fn last_hidden(&mut self, mlp: &Mlp, input: &[f64], out: &mut [f64; LAST_HIDDEN]) -> bool {
        assert_eq!(
            input.len(),
            self.input.len(),
            "LocalAffine::last_hidden: input length"
        );
        if self.state != State::Empty && self.near_anchor(input) {
            if self.state == State::Anchored {
                self.linearize(mlp);
            }
            self.set_offset(&input[self.cols.clone()]);
            if self.evaluate(out) {
                return true;
            }
            // Outside the region: a forward pass, the anchor kept.
            forward(mlp, input, &mut self.spare, &mut self.h, out);
            return false;
        }
        self.input.copy_from_slice(input);
        let (z, h) = (&mut self.z, &mut self.h);
        mlp.affine(0, input, &mut z[0]);
        relu(&z[0], &mut h[0]);
        mlp.affine(1, &h[0], &mut z[1]);
        relu(&z[1], &mut h[1]);
        mlp.affine(2, &h[1], &mut z[2]);
        relu(&z[2], out);
        self.state = State::Anchored;
        self.anchor += 1;
        false
    }

    /// `last_hidden` of the anchor's input with its columns set to `moved` (the caller knows
    /// that the rest is the anchor's: it saves writing and comparing the whole input). The
    /// same values as `last_hidden` of that input; false (a forward pass) outside the region.
    /// Panics without an anchor.
    pub fn last_hidden_moved(
        &mut self,
        mlp: &Mlp,
        moved: &[f64],
        out: &mut [f64; LAST_HIDDEN],
    ) -> bool {
        assert!(
            self.state != State::Empty,
            "LocalAffine::last_hidden_moved without an anchor"
        );
        if self.state == State::Anchored {
            self.linearize(mlp);
        }
        self.set_offset(moved);
        if self.evaluate(out) {
            return true;
        }
        self.moved.copy_from_slice(&self.input);
        self.moved[self.cols.clone()].copy_from_slice(moved);
        forward(mlp, &self.moved, &mut self.spare, &mut self.h, out);
        false
    }

    /// The anchor this map is at (a new number at every anchor), None without one.
    pub fn anchor(&self) -> Option<u64> {
        (self.state != State::Empty).then_some(self.anchor)
    }

    /// x_c - x0_c of the last candidate that `last_hidden` or `last_hidden_moved` took from
    /// the map (when they returned true).
    pub fn offset(&self) -> &[f64] {
        &self.dx
    }

    /// The last hidden layer's pre-activation at the anchor, z_3(x0), and its slope M_3,
    /// column-major (`widths()[2]` rows, one column per input column of the map): on the
    /// anchor's region varphi = relu(z_3(x0)) + D_3 M_3 (x_c - x0_c). None without an anchor.
    pub fn slopes(&mut self, mlp: &Mlp) -> Option<(&[f64], &[f64])> {
        match self.state {
            State::Empty => return None,
            State::Anchored => self.linearize(mlp),
            State::Linear => {}
        }
        Some((&self.z[2], &self.m[2]))
    }

    /// Whether `input` equals the anchor's outside the columns.
    fn near_anchor(&self, input: &[f64]) -> bool {
        let c = &self.cols;
        input[..c.start] == self.input[..c.start] && input[c.end..] == self.input[c.end..]
    }

    /// M_1 = W_1[:, c], M_l = W_l D_{l-1} M_{l-1}.
    fn linearize(&mut self, mlp: &Mlp) {
        let k = self.cols.len();
        let [w1, w2, w3] = mlp.widths();
        let t1 = mlp.transposed(0);
        for c in 0..k {
            let j = self.cols.start + c;
            self.m[0][c * w1..(c + 1) * w1].copy_from_slice(&t1[j * w1..(j + 1) * w1]);
        }
        let (m0, rest) = self.m.split_at_mut(1);
        let (m1, m2) = rest.split_at_mut(1);
        propagate(mlp.transposed(1), &self.z[0], &m0[0], &mut m1[0], w2, k);
        propagate(mlp.transposed(2), &self.z[1], &m1[0], &mut m2[0], w3, k);
        for l in 0..2 {
            let (z0, m) = (&self.z[l], &self.m[l]);
            let n = z0.len();
            let reach = &mut self.reach[l];
            for (i, r) in reach.iter_mut().enumerate() {
                let slope: f64 = (0..k).map(|c| m[c * n + i].abs()).sum();
                *r = z0[i].abs() / slope;
            }
            // 0 / 0 (a unit at zero that does not move) is NaN: tested, as any unit at zero.
            for r in reach.iter_mut().filter(|r| r.is_nan()) {
                *r = 0.0;
            }
            let order = &mut self.order[l];
            order.sort_unstable_by(|&a, &b| reach[a].total_cmp(&reach[b]));
            for (slot, &i) in order.iter().enumerate() {
                self.spare[slot] = reach[i];
            }
            reach.copy_from_slice(&self.spare[..n]);
        }
        self.state = State::Linear;
    }

    /// dx = x_c - x0_c for the columns' values `moved`.
    fn set_offset(&mut self, moved: &[f64]) {
        for (d, (x, x0)) in self
            .dx
            .iter_mut()
            .zip(moved.iter().zip(&self.input[self.cols.clone()]))
        {
            *d = x - x0;
        }
    }

    wide_kernel! {
        /// The map at the offset `dx`; false when a unit changes sign there. In the first two
        /// layers only the units whose reach (`order`) is within max_c |dx_c| are evaluated: the
        /// others keep their sign by |z_l(x) - z_l(x0)| <= sum_c |M_l[i, c]| |dx_c|, with a
        /// relative margin of 1e-9 that rounding (about 1e-15 here) cannot cross, so the test
        /// decides as evaluating every unit would, and the same units' values come out.
        fn evaluate(&mut self, out: &mut [f64; LAST_HIDDEN]) -> bool
            = evaluate_wide / evaluate_portable;
    }

    #[inline(always)]
    fn evaluate_portable(&mut self, out: &mut [f64; LAST_HIDDEN]) -> bool {
        let size: f64 = self.dx.iter().map(|d| d.abs()).sum();
        if !size.is_finite() {
            return false;
        }
        let limit = self.dx.iter().fold(0.0, |m: f64, d| m.max(d.abs())) * (1.0 + 1e-9);
        for l in 0..2 {
            let (z0, m) = (&self.z[l], &self.m[l]);
            let n = z0.len();
            for (&i, &reach) in self.order[l].iter().zip(&self.reach[l]) {
                if reach > limit {
                    break;
                }
                let mut z = z0[i];
                for (c, &d) in self.dx.iter().enumerate() {
                    z += d * m[c * n + i];
                }
                if (z > 0.0) != (z0[i] > 0.0) {
                    return false;
                }
            }
        }
        // The last layer in full: its values are the output.
        let z0 = &self.z[2];
        let n = z0.len();
        let z = &mut self.spare[..n];
        z.copy_from_slice(z0);
        for (c, &d) in self.dx.iter().enumerate() {
            axpy(d, &self.m[2][c * n..(c + 1) * n], z);
        }
        if z.iter().zip(z0).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            return false;
        }
        relu(&self.spare[..LAST_HIDDEN], out);
        true
    }
}

/// `out` = `Mlp::last_hidden(input)` by a forward pass through the scratch `z` (the widest
/// layer) and `h` (the first two layers' activations).
fn forward(
    mlp: &Mlp,
    input: &[f64],
    z: &mut [f64],
    h: &mut [Vec<f64>; 2],
    out: &mut [f64; LAST_HIDDEN],
) {
    let [w1, w2, w3] = mlp.widths();
    mlp.affine(0, input, &mut z[..w1]);
    relu(&z[..w1], &mut h[0]);
    mlp.affine(1, &h[0], &mut z[..w2]);
    relu(&z[..w2], &mut h[1]);
    mlp.affine(2, &h[1], &mut z[..w3]);
    relu(&z[..w3], out);
}

/// y += a x.
#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

wide_kernel! {
    /// m_out = W D(z) m_in (both column-major, `units` rows out, k columns), from W^T row-major
    /// in `t`: each active unit j adds m_in[j, c] times row j of W^T to column c.
    fn propagate(t: &[f64], z: &[f64], m_in: &[f64], m_out: &mut [f64], units: usize, k: usize)
        = propagate_wide / propagate_portable;
}

#[inline(always)]
fn propagate_portable(
    t: &[f64],
    z: &[f64],
    m_in: &[f64],
    m_out: &mut [f64],
    units: usize,
    k: usize,
) {
    let n_in = z.len();
    m_out[..units * k].fill(0.0);
    for (j, _) in z.iter().enumerate().filter(|(_, &zj)| zj > 0.0) {
        let row = &t[j * units..(j + 1) * units];
        for c in 0..k {
            axpy(
                m_in[c * n_in + j],
                row,
                &mut m_out[c * units..(c + 1) * units],
            );
        }
    }
}

fn relu(z: &[f64], h: &mut [f64]) {
    for (h, &z) in h.iter_mut().zip(z) {
        *h = z.max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{robot_columns, MlpScratch};
    use crate::test_support::lcg;

    /// The shipped network, its robot columns, and the window of a person walking towards
    /// their goal past a robot 2 to 3 m away.
    fn scene() -> (Mlp, Range<usize>, Vec<f64>) {
        let w = crate::estimate::network::default_weights().unwrap();
        let mlp = w.network();
        let mut history = crate::nn::History::new(w.dim, w.history);
        for k in 0..=w.history {
            let t = 0.1 * k as f64;
            let x_h = [1.0 + 0.8 * t, 0.2, 0.8, 0.0];
            let x_r = [-1.5 + 0.5 * t, 1.0, 0.5, -0.1];
            history.push(&x_h, &x_r, &[6.0, 0.0]);
        }
        let mut input = vec![0.0; mlp.input_len()];
        history.write_input(&mut input);
        (mlp, robot_columns(w.dim, w.history), input)
    }

    fn forward(mlp: &Mlp, input: &[f64]) -> [f64; LAST_HIDDEN] {
        let mut out = [0.0; LAST_HIDDEN];
        mlp.last_hidden(input, &mut MlpScratch::new(mlp), &mut out);
        out
    }

    fn assert_close(a: &[f64; LAST_HIDDEN], b: &[f64; LAST_HIDDEN]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} against {y}");
        }
    }

    #[test]
    fn every_candidate_that_moves_the_columns_gets_the_forward_passs_varphi() {
        let (mlp, cols, anchor) = scene();
        let mut map = LocalAffine::new(&mlp, cols.clone());
        let mut out = [0.0; LAST_HIDDEN];
        assert!(
            !map.last_hidden(&mlp, &anchor, &mut out),
            "the first input is the anchor"
        );
        assert_eq!(out, forward(&mlp, &anchor), "the anchor is a forward pass");
        let (mut seed, mut from_map) = (11, 0);
        for scale in [1e-6, 1e-3, 0.05, 0.5, 3.0] {
            for _ in 0..100 {
                let mut x = anchor.clone();
                for j in cols.clone() {
                    x[j] += scale * lcg(&mut seed);
                }
                from_map += map.last_hidden(&mlp, &x, &mut out) as usize;
                assert_close(&out, &forward(&mlp, &x));
            }
        }
        // Small moves stay in the anchor's region, large ones leave it: both paths ran.
        assert!(from_map >= 200, "{from_map} of 500 from the map");
        assert!(
            from_map < 500,
            "every candidate from the map: the large moves left no region"
        );
    }

    #[test]
    fn tiny_moves_come_from_the_map_and_another_window_is_a_new_anchor() {
        let (mlp, cols, anchor) = scene();
        let mut map = LocalAffine::new(&mlp, cols.clone());
        let mut out = [0.0; LAST_HIDDEN];
        map.last_hidden(&mlp, &anchor, &mut out);
        let mut near = anchor.clone();
        near[cols.start] += 1e-9;
        assert!(map.last_hidden(&mlp, &near, &mut out));
        assert_close(&out, &forward(&mlp, &near));
        // A change outside the columns (an older sample) is another window: a forward pass,
        // which becomes the anchor of the next candidates.
        let mut other = anchor.clone();
        other[0] += 0.5;
        assert!(!map.last_hidden(&mlp, &other, &mut out));
        assert_eq!(out, forward(&mlp, &other));
        let mut near_other = other.clone();
        near_other[cols.end - 1] -= 1e-9;
        assert!(map.last_hidden(&mlp, &near_other, &mut out));
        assert_close(&out, &forward(&mlp, &near_other));
        // Cleared, the next input is an anchor again, even the same one.
        map.clear();
        assert!(!map.last_hidden(&mlp, &near_other, &mut out));
    }

    /// `last_hidden_moved` with the columns' values is `last_hidden` of the whole input, bit
    /// for bit, on the map and off it; and its region test (units beyond their reach
    /// skipped) decides as testing every unit of every layer does.
    #[test]
    fn moved_columns_give_the_whole_inputs_bits_and_decisions() {
        let (mlp, cols, anchor) = scene();
        let (mut full, mut moved) = (
            LocalAffine::new(&mlp, cols.clone()),
            LocalAffine::new(&mlp, cols.clone()),
        );
        let (mut a, mut b) = ([0.0; LAST_HIDDEN], [0.0; LAST_HIDDEN]);
        full.last_hidden(&mlp, &anchor, &mut a);
        moved.last_hidden(&mlp, &anchor, &mut b);
        let first = moved.anchor();
        let (mut seed, mut outside) = (23, 0);
        for scale in [1e-6, 1e-2, 0.1, 0.5, 2.0] {
            for _ in 0..200 {
                let mut x = anchor.clone();
                for j in cols.clone() {
                    x[j] += scale * lcg(&mut seed);
                }
                let on_full = full.last_hidden(&mlp, &x, &mut a);
                let on_moved = moved.last_hidden_moved(&mlp, &x[cols.clone()], &mut b);
                assert_eq!((on_full, a), (on_moved, b));
                // Every unit's sign at the map's z_l against the anchor's.
                let mut keeps = true;
                for l in 0..3 {
                    let n = moved.z[l].len();
                    for i in 0..n {
                        let mut z = moved.z[l][i];
                        for (c, &d) in moved.dx.iter().enumerate() {
                            z += d * moved.m[l][c * n + i];
                        }
                        keeps &= (z > 0.0) == (moved.z[l][i] > 0.0);
                    }
                }
                assert_eq!(on_moved, keeps, "the region test at scale {scale}");
                if on_moved {
                    let off: Vec<f64> = cols.clone().map(|j| x[j] - anchor[j]).collect();
                    assert_eq!(moved.offset(), &off[..]);
                } else {
                    outside += 1;
                }
            }
        }
        assert!(
            outside > 50 && outside < 900,
            "{outside} of 1000 outside the region"
        );
        assert_eq!(moved.anchor(), first, "moving the columns keeps the anchor");
        // The slopes are the last layer's: relu(z_3 + M_3 dx) is the output on the region.
        let (z3, m3) = moved.slopes(&mlp).expect("anchored");
        let (z3, m3) = (z3.to_vec(), m3.to_vec());
        let mut x = anchor.clone();
        x[cols.start] += 1e-4;
        assert!(moved.last_hidden_moved(&mlp, &x[cols.clone()], &mut b));
        for (i, &out) in b.iter().enumerate() {
            let z = z3[i] + 1e-4 * m3[i];
            assert!((z.max(0.0) - out).abs() <= 1e-12 * (1.0 + out.abs()));
        }
        moved.clear();
        assert_eq!(moved.anchor(), None);
        moved.last_hidden(&mlp, &anchor, &mut b);
        assert_ne!(moved.anchor(), first, "a new anchor has a new number");
    }
}
