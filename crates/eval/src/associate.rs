//! Matching an estimate to a reference by timestamp, as `evo` does: each estimated pose takes
//! the reference pose closest in time, if within `max_dt`, each reference pose used once.

/// Index pairs `(estimate, reference)` in increasing time; timestamps must be sorted.
pub fn associate(estimate: &[f64], reference: &[f64], max_dt: f64) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    let mut j = 0;
    for (i, &t) in estimate.iter().enumerate() {
        while j + 1 < reference.len() && (reference[j + 1] - t).abs() <= (reference[j] - t).abs() {
            j += 1;
        }
        if j < reference.len()
            && (reference[j] - t).abs() <= max_dt
            && pairs.last().is_none_or(|&(_, k)| k < j)
        {
            pairs.push((i, j));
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
}
