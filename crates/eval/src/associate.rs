//! Matching an estimate to a reference by timestamp with evo's rule (`evo.core.sync`): every
//! pose of the shorter trajectory (the estimate when both are as long) takes the pose of the
//! longer one closest in time, the earlier on a tie, if within `max_dt`. A pose of the longer
//! trajectory may serve more than one.

/// Index pairs `(estimate, reference)`, in the order of the shorter trajectory; timestamps
/// must be sorted.
pub fn associate(estimate: &[f64], reference: &[f64], max_dt: f64) -> Vec<(usize, usize)> {
    if estimate.len() > reference.len() {
        return nearest_pairs(reference, estimate, max_dt)
            .into_iter()
            .map(|(r, e)| (e, r))
            .collect();
    }
    nearest_pairs(estimate, reference, max_dt)
}

/// For each of `short`, the closest of `long` (sorted), the first on a tie, within `max_dt`.
fn nearest_pairs(short: &[f64], long: &[f64], max_dt: f64) -> Vec<(usize, usize)> {
    let mut pairs = Vec::with_capacity(short.len());
    if long.is_empty() {
        return pairs;
    }
    for (i, &t) in short.iter().enumerate() {
        // The first of `long` at or after t, and the one before it.
        let after = long.partition_point(|&u| u < t);
        // The stamp before t, at its first occurrence (argmin's choice among equals).
        let before = after
            .checked_sub(1)
            .map(|k| long.partition_point(|&u| u < long[k]));
        let candidates = [before, (after < long.len()).then_some(after)];
        let mut best: Option<(usize, f64)> = None;
        for j in candidates.into_iter().flatten() {
            let d = (long[j] - t).abs();
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((j, d));
            }
        }
        if let Some((j, d)) = best {
            if d <= max_dt {
                pairs.push((i, j));
            }
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_within_the_tolerance() {
        let est = [0.0, 1.004, 2.5, 3.0];
        let gt = [0.001, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(associate(&est, &gt, 0.01), vec![(0, 0), (1, 1), (3, 3)]);
        assert!(associate(&est, &[], 0.01).is_empty());
    }

    #[test]
    fn the_shorter_side_leads_and_ties_take_the_earlier_pose() {
        // A longer estimate: each reference pose takes its nearest estimate, which may repeat.
        let est = [0.0, 0.004, 0.5, 1.0, 1.006];
        let gt = [0.002, 1.003];
        assert_eq!(associate(&est, &gt, 0.01), vec![(0, 0), (3, 1)]);
        // A longer reference: one reference pose may serve two estimated ones.
        let gt = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(associate(&[0.999, 1.001], &gt, 0.01), vec![(0, 1), (1, 1)]);
        // Equidistant: the earlier.
        assert_eq!(associate(&[1.5], &[1.0, 2.0, 3.0], 1.0), vec![(0, 0)]);
        assert_eq!(associate(&[1.5], &[1.0, 1.0, 2.0], 1.0), vec![(0, 0)]);
    }
}
