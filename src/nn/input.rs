//! The network input: a short, translation-invariant history window.
//!
//! For step k with history H the input holds the H + 1 entries j = k-H ..= k, oldest first;
//! each entry is, with D the position dimension and p_H(k) the person's *current* position,
//!
//! ```text
//! [ p_H(j) - p_H(k) (D) | v_H(j) (D) | p_R(j) - p_H(k) (D) | v_R(j) (D) | g(j) - p_H(k) (D) ]
//! ```
//!
//! i.e. 5 D values (10 in the plane), so the input has `input_len(D, H) = (H + 1) 5 D` values.
//! Every position is relative to p_H(k), so the input (and the prediction of the displacement
//! x_H(k+1) - x_H(k)) does not change when the whole scene is translated.
//!
//! [`History`] is the ring the agent keeps at run time; the training set is built with the same
//! type, so training and run-time inputs are the same function of the observed samples.

use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Values per history entry: 5 D (relative person position, person velocity, relative robot
/// position, robot velocity, relative goal).
pub fn entry_len(dim: usize) -> usize {
    5 * dim
}

/// Length of the network input for position dimension `dim` and `history` past steps.
pub fn input_len(dim: usize, history: usize) -> usize {
    (history + 1) * entry_len(dim)
}

/// The input columns of the newest entry's robot part, [p_R(k) - p_H(k), v_R(k)] (2 D
/// columns): the only columns that differ between the candidate controls of one step (see
/// `Mlp::first_layer_partial`).
pub fn robot_columns(dim: usize, history: usize) -> Range<usize> {
    let start = history * entry_len(dim) + 2 * dim;
    start..start + 2 * dim
}

/// Default number of past steps in the input window.
pub const DEFAULT_HISTORY: usize = 3;

/// A fixed-capacity ring of the last H + 1 samples (x_H, x_R, goal).
///
/// Before H + 1 samples have been pushed, the window is padded by repeating the *oldest*
/// sample pushed so far (as if the scene had been at rest in that state before): with a
/// single sample the input is H + 1 copies of its entry. `push` and the `write_*` methods do
/// not allocate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct History {
    dim: usize,
    history: usize,
    /// Ring storage: `history + 1` slots of [x_H (2D), x_R (2D), goal (D)].
    buf: Vec<f64>,
    /// Slot of the oldest sample.
    start: usize,
    /// Number of samples held (<= history + 1).
    len: usize,
}

impl History {
    /// An empty ring for position dimension `dim` (>= 1) and `history` past steps.
    pub fn new(dim: usize, history: usize) -> Self {
        assert!(dim >= 1, "History: dim must be >= 1");
        History {
            dim,
            history,
            buf: vec![0.0; (history + 1) * 5 * dim],
            start: 0,
            len: 0,
        }
    }

    /// Makes this ring a copy of `other`, reusing its buffer: no allocation when both have
    /// the same shape (the agent's per-step backup).
    pub fn copy_from(&mut self, other: &History) {
        self.dim = other.dim;
        self.history = other.history;
        self.buf.clone_from(&other.buf);
        self.start = other.start;
        self.len = other.len;
    }

    /// Whether the ring's bookkeeping fits its buffer (a restored ring must, or reading it
    /// would index out of bounds), and every sample is finite.
    pub fn is_consistent(&self) -> bool {
        self.dim >= 1
            && self.history < 1 << 16
            && self.buf.len() == self.capacity() * self.slot_len()
            && self.start < self.capacity()
            && self.len <= self.capacity()
            && self.buf.iter().all(|v| v.is_finite())
    }

    /// Position dimension D.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of past steps H (the window has H + 1 entries).
    pub fn history(&self) -> usize {
        self.history
    }

    /// Length of the input this ring writes.
    pub fn input_len(&self) -> usize {
        input_len(self.dim, self.history)
    }

    fn capacity(&self) -> usize {
        self.history + 1
    }

    fn slot_len(&self) -> usize {
        5 * self.dim
    }

    /// Number of samples held (at most H + 1).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample has been pushed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether H + 1 samples are held (no padding in the input).
    pub fn is_full(&self) -> bool {
        self.len == self.capacity()
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.start = 0;
        self.len = 0;
    }

    fn check(&self, x_h: &[f64], x_r: &[f64], goal: &[f64]) {
        let d = self.dim;
        assert!(
            x_h.len() == 2 * d && x_r.len() == 2 * d && goal.len() == d,
            "History: expected states of length {} and a goal of length {d}, got {}, {}, {}",
            2 * d,
            x_h.len(),
            x_r.len(),
            goal.len()
        );
    }

    /// Appends a sample, dropping the oldest when full.
    pub fn push(&mut self, x_h: &[f64], x_r: &[f64], goal: &[f64]) {
        self.check(x_h, x_r, goal);
        let cap = self.capacity();
        let slot = if self.len < cap {
            self.len += 1;
            (self.start + self.len - 1) % cap
        } else {
            let s = self.start;
            self.start = (self.start + 1) % cap;
            s
        };
        let d = self.dim;
        let l = self.slot_len();
        let dst = &mut self.buf[slot * l..(slot + 1) * l];
        dst[..2 * d].copy_from_slice(x_h);
        dst[2 * d..4 * d].copy_from_slice(x_r);
        dst[4 * d..].copy_from_slice(goal);
    }

    /// The i-th sample held, oldest first (i < len).
    fn sample(&self, i: usize) -> &[f64] {
        let l = self.slot_len();
        let slot = (self.start + i) % self.capacity();
        &self.buf[slot * l..(slot + 1) * l]
    }

    /// Writes the input of the newest sample into `out` (length `input_len`). Panics when
    /// the ring is empty.
    pub fn write_input(&self, out: &mut [f64]) {
        assert!(self.len > 0, "History::write_input on an empty history");
        assert_eq!(
            out.len(),
            self.input_len(),
            "History::write_input: output length"
        );
        let newest = self.sample(self.len - 1);
        self.write_window(0, self.len, None, &newest[..self.dim], out);
    }

    /// Writes the input as if (`x_h`, `x_r`, `goal`) had been pushed, without changing the
    /// ring: the candidate next step of the exploration objective.
    pub fn write_input_with_last(&self, x_h: &[f64], x_r: &[f64], goal: &[f64], out: &mut [f64]) {
        self.check(x_h, x_r, goal);
        assert_eq!(
            out.len(),
            self.input_len(),
            "History::write_input: output length"
        );
        // Logical window: the newest `kept` held samples, then the new one.
        let kept = self.len.min(self.capacity() - 1);
        let reference = &x_h[..self.dim];
        self.write_window(
            self.len - kept,
            kept,
            Some([x_h, x_r, goal]),
            reference,
            out,
        );
    }

    /// Writes the window of held samples `first .. first + kept`, then `last` if given,
    /// relative to `reference`; the oldest entry is repeated to fill the window.
    fn write_window(
        &self,
        first: usize,
        kept: usize,
        last: Option<[&[f64]; 3]>,
        reference: &[f64],
        out: &mut [f64],
    ) {
        let d = self.dim;
        let total = kept + usize::from(last.is_some());
        let pad = self.capacity() - total;
        for (e, chunk) in out.chunks_exact_mut(entry_len(d)).enumerate() {
            let i = e.saturating_sub(pad);
            match last {
                Some([h, r, g]) if i == kept => write_entry(d, h, r, g, reference, chunk),
                _ => {
                    let s = self.sample(first + i);
                    write_entry(
                        d,
                        &s[..2 * d],
                        &s[2 * d..4 * d],
                        &s[4 * d..],
                        reference,
                        chunk,
                    );
                }
            }
        }
    }
}

/// One entry [p_H - ref, v_H, p_R - ref, v_R, g - ref].
fn write_entry(
    d: usize,
    x_h: &[f64],
    x_r: &[f64],
    goal: &[f64],
    reference: &[f64],
    out: &mut [f64],
) {
    for i in 0..d {
        out[i] = x_h[i] - reference[i];
        out[d + i] = x_h[d + i];
        out[4 * d + i] = goal[i] - reference[i];
    }
    write_robot_part(d, x_r, reference, &mut out[2 * d..4 * d]);
}

/// An entry's robot part [p_R - ref, v_R] (2 D values, the `robot_columns` of the newest
/// entry): what a step's candidates change.
pub fn write_robot_part(d: usize, x_r: &[f64], reference: &[f64], out: &mut [f64]) {
    for i in 0..d {
        out[i] = x_r[i] - reference[i];
        out[d + i] = x_r[d + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64) -> ([f64; 4], [f64; 4], [f64; 2]) {
        (
            [t, 2.0 * t, 0.1 * t, -0.1 * t],
            [10.0 + t, -t, 0.5, t * t],
            [100.0 - t, 3.0],
        )
    }

    fn entry(t: f64, reference: [f64; 2]) -> Vec<f64> {
        let (h, r, g) = sample(t);
        let mut e = vec![0.0; 10];
        write_entry(2, &h, &r, &g, &reference, &mut e);
        e
    }

    #[test]
    fn layout_and_lengths() {
        assert_eq!(input_len(2, 3), 40);
        assert_eq!(input_len(3, 3), 60);
        assert_eq!(robot_columns(2, 3), 34..38);
        let e = entry(2.0, [1.0, 1.0]);
        assert_eq!(
            e,
            vec![1.0, 3.0, 0.2, -0.2, 11.0, -3.0, 0.5, 4.0, 97.0, 2.0]
        );
    }

    #[test]
    fn ring_order_padding_and_wraparound() {
        let mut h = History::new(2, 3);
        assert!(h.is_empty() && !h.is_full());
        let mut out = vec![0.0; 40];
        let (a, b, c) = sample(1.0);
        h.push(&a, &b, &c);
        h.write_input(&mut out);
        // One sample: four copies of its own entry (relative to itself).
        let e1 = entry(1.0, [1.0, 2.0]);
        for k in 0..4 {
            assert_eq!(&out[k * 10..(k + 1) * 10], &e1[..], "entry {k}");
        }
        let (a, b, c) = sample(2.0);
        h.push(&a, &b, &c);
        h.write_input(&mut out);
        let r = [2.0, 4.0];
        let expect: Vec<f64> = [1.0, 1.0, 1.0, 2.0]
            .iter()
            .flat_map(|&t| entry(t, r))
            .collect();
        assert_eq!(out, expect);
        for t in 3..=7 {
            let (a, b, c) = sample(t as f64);
            h.push(&a, &b, &c);
        }
        assert!(h.is_full());
        assert_eq!(h.len(), 4);
        h.write_input(&mut out);
        let r = [7.0, 14.0];
        let expect: Vec<f64> = [4.0, 5.0, 6.0, 7.0]
            .iter()
            .flat_map(|&t| entry(t, r))
            .collect();
        assert_eq!(out, expect, "oldest first after wrap-around");
    }

    #[test]
    fn write_with_last_equals_push_then_write() {
        let mut h = History::new(2, 3);
        let mut a_out = vec![0.0; 40];
        let mut b_out = vec![0.0; 40];
        for t in 0..9 {
            let (x, r, g) = sample(0.7 * t as f64 + 0.3);
            let before = h.clone();
            h.write_input_with_last(&x, &r, &g, &mut a_out);
            assert_eq!(h, before, "write_input_with_last must not mutate");
            h.push(&x, &r, &g);
            h.write_input(&mut b_out);
            assert_eq!(a_out, b_out, "after {} pushes", t + 1);
        }
    }

    #[test]
    fn translation_invariant() {
        let mut h1 = History::new(2, 2);
        let mut h2 = History::new(2, 2);
        let shift = [5.5, -3.25];
        for t in 0..4 {
            let (x, r, g) = sample(t as f64);
            h1.push(&x, &r, &g);
            let xs = [x[0] + shift[0], x[1] + shift[1], x[2], x[3]];
            let rs = [r[0] + shift[0], r[1] + shift[1], r[2], r[3]];
            let gs = [g[0] + shift[0], g[1] + shift[1]];
            h2.push(&xs, &rs, &gs);
        }
        let mut o1 = vec![0.0; 30];
        let mut o2 = vec![0.0; 30];
        h1.write_input(&mut o1);
        h2.write_input(&mut o2);
        for (a, b) in o1.iter().zip(&o2) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn serde_round_trip() {
        let mut h = History::new(2, 3);
        let (x, r, g) = sample(1.5);
        h.push(&x, &r, &g);
        let text = serde_json::to_string(&h).unwrap();
        let back: History = serde_json::from_str(&text).unwrap();
        assert_eq!(back, h);
    }
}
