//! A fast test that every value of a slice is finite, for the step's net (`Agent::step` checks
//! thousands of statistics every step for the network model).

/// Whether every value is finite. `v * 0` is 0 for a finite value and NaN for an infinite or
/// NaN one (so no sum can overflow), and four independent sums let the compiler pipeline and
/// vectorize what `iter().all(is_finite)` does one branch at a time.
#[inline]
pub fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            acc[k] += c[k] * 0.0;
        }
    }
    for x in rest {
        acc[0] += x * 0.0;
    }
    (acc[0] + acc[1] + acc[2] + acc[3]) == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_non_finite_value_wherever_it_is() {
        for len in [0usize, 1, 3, 4, 5, 17, 1089] {
            let mut v: Vec<f64> = (0..len).map(|i| (i as f64 - 7.0) * 1e300).collect();
            assert!(all_finite(&v), "{len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for i in 0..len {
                    let keep = v[i];
                    v[i] = bad;
                    assert!(!all_finite(&v), "{len} {i} {bad}");
                    v[i] = keep;
                }
            }
        }
        assert!(all_finite(&[
            f64::MAX,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE
        ]));
    }
}
