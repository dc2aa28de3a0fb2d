//! Medians of depths: the scale a threshold in metres is taken against.

use crate::CameraFromWorld;
use nalgebra::Point3;

/// The upper median (element `len / 2` in order) of `values`, reordering them; `None` when
/// empty.
pub fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    Some(*values.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// Median depth of `points` in `pose`, over those in front of it (0 when none is).
pub fn median_depth<'a>(
    pose: &CameraFromWorld,
    points: impl Iterator<Item = &'a Point3<f64>>,
) -> f64 {
    let mut d: Vec<f64> = points
        .map(|p| pose.transform_point(p).z)
        .filter(|z| *z > 0.0)
        .collect();
    upper_median(&mut d).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn the_upper_median_is_the_middle_of_the_sorted_values(
            values in proptest::collection::vec(-1e6f64..1e6, 0..50)
        ) {
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let mut v = values;
            prop_assert_eq!(upper_median(&mut v), sorted.get(sorted.len() / 2).copied());
        }
    }

    #[test]
    fn points_behind_the_camera_have_no_depth() {
        let points = [
            Point3::new(0.0, 0.0, 2.0),
            Point3::new(0.0, 0.0, -5.0),
            Point3::new(1.0, 0.0, 4.0),
        ];
        let pose = CameraFromWorld::identity();
        assert_eq!(median_depth(&pose, points.iter()), 4.0);
        assert_eq!(median_depth(&pose, points[1..2].iter()), 0.0);
    }
}
