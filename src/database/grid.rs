//! Serpentine (boustrophedon) ordering of a multi-dimensional grid, so that a sweep
//! visits neighbours one after the other and each equilibrium warm-starts from the last.

/// The points of a grid with `dims[k]` values along axis `k`, in serpentine order: the
/// last axis varies fastest, and every axis reverses direction each time a slower axis
/// steps, so consecutive points differ by one step along exactly one axis (a reflected
/// mixed-radix Gray code).
///
/// ```
/// use magplan::database::serpentine;
/// assert_eq!(
///     serpentine(&[2, 3]),
///     vec![vec![0, 0], vec![0, 1], vec![0, 2], vec![1, 2], vec![1, 1], vec![1, 0]]
/// );
/// ```
pub fn serpentine(dims: &[usize]) -> Vec<Vec<usize>> {
    if dims.contains(&0) {
        return Vec::new();
    }
    let total: usize = dims.iter().product();
    let mut out = Vec::with_capacity(total);
    let mut index = vec![0usize; dims.len()];
    let mut forward = vec![true; dims.len()];
    out.push(index.clone());
    for _ in 1..total {
        // Step the fastest axis that can still move in its direction; the faster axes
        // behind it (all at an end) reverse.
        let mut k = dims.len();
        while k > 0 {
            k -= 1;
            let can = if forward[k] {
                index[k] + 1 < dims[k]
            } else {
                index[k] > 0
            };
            if can {
                if forward[k] {
                    index[k] += 1;
                } else {
                    index[k] -= 1;
                }
                for f in forward.iter_mut().skip(k + 1) {
                    *f = !*f;
                }
                break;
            }
        }
        out.push(index.clone());
    }
    out
}

/// `count` values from `start` in steps of `step` (inclusive of the end when it lands on
/// the grid): `axis(-40.0, -5.0, 5.0)` is −40, −35, …, −5.
pub fn axis(start: f64, end: f64, step: f64) -> Vec<f64> {
    let usable = step > 0.0 && start.is_finite() && end.is_finite() && end >= start;
    if !usable {
        return if start.is_finite() && start == end {
            vec![start]
        } else {
            Vec::new()
        };
    }
    let n = ((end - start) / step + 1e-9).floor() as usize + 1;
    (0..n).map(|i| start + step * i as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    #[test]
    fn axis_includes_both_ends() {
        assert_eq!(axis(-40.0, -5.0, 5.0).len(), 8);
        assert_eq!(axis(0.0, 15.0, 1.0).len(), 16);
        assert_eq!(axis(0.0, 0.0, 1.0), vec![0.0]);
        assert!(axis(1.0, 0.0, 1.0).is_empty());
    }

    proptest! {
        /// Against the slow reference (every point of the grid, as a set): each point once,
        /// and each step moves one axis by one.
        #[test]
        fn serpentine_covers_once_by_unit_steps(dims in proptest::collection::vec(1usize..5, 1..5)) {
            let order = serpentine(&dims);
            let total: usize = dims.iter().product();
            prop_assert_eq!(order.len(), total);
            let set: BTreeSet<_> = order.iter().cloned().collect();
            prop_assert_eq!(set.len(), total);
            for p in &order {
                for (i, d) in p.iter().zip(&dims) {
                    prop_assert!(i < d);
                }
            }
            for w in order.windows(2) {
                let moved: usize = w[0].iter().zip(&w[1]).map(|(a, b)| a.abs_diff(*b)).sum();
                prop_assert_eq!(moved, 1);
            }
        }
    }
}
