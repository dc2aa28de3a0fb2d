//! The tracked points of the state, struct-of-arrays so that KLT reads the pixels as one
//! contiguous slice: keypoints P (a landmark each) and candidates C with their first
//! observation F and the frame of T.

use nalgebra::{Point2, Vector3};

/// Marks a track without a landmark: a candidate.
pub(crate) const CANDIDATE: u32 = u32::MAX;

/// Every live track. Ids grow monotonically and order is kept under removal, so each array is
/// sorted by id.
#[derive(Debug, Default, Clone)]
pub(crate) struct Tracks {
    /// Current pixel.
    pub px: Vec<[f32; 2]>,
    /// Track id, unique over the run.
    pub id: Vec<u64>,
    /// Landmark index, or [`CANDIDATE`].
    pub landmark: Vec<u32>,
    /// Frame of the first observation.
    pub first_frame: Vec<usize>,
    /// Pixel of the first observation.
    pub first_px: Vec<[f32; 2]>,
    /// Unit bearing of the first observation, in that camera's frame.
    pub first_bearing: Vec<Vector3<f64>>,
    /// Frames tracked.
    pub age: Vec<u32>,
    /// Displacement over the last frame, pixels (the guess of the next).
    pub flow: Vec<[f32; 2]>,
}

/// A track's `[f32; 2]` pixel as the geometry crates take it.
pub(crate) fn pixel(p: [f32; 2]) -> Point2<f64> {
    Point2::new(p[0] as f64, p[1] as f64)
}

/// Keeps `v[i]` where `keep[i]`.
pub(crate) fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        keep[i - 1]
    });
}

impl Tracks {
    pub fn len(&self) -> usize {
        self.px.len()
    }

    pub fn clear(&mut self) {
        self.px.clear();
        self.id.clear();
        self.landmark.clear();
        self.first_frame.clear();
        self.first_px.clear();
        self.first_bearing.clear();
        self.age.clear();
        self.flow.clear();
    }

    /// Keeps the tracks where `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        debug_assert_eq!(keep.len(), self.len());
        retain_by(&mut self.px, keep);
        retain_by(&mut self.id, keep);
        retain_by(&mut self.landmark, keep);
        retain_by(&mut self.first_frame, keep);
        retain_by(&mut self.first_px, keep);
        retain_by(&mut self.first_bearing, keep);
        retain_by(&mut self.age, keep);
        retain_by(&mut self.flow, keep);
    }

    /// Appends a new track.
    pub fn push(
        &mut self,
        id: u64,
        px: [f32; 2],
        frame: usize,
        bearing: Vector3<f64>,
        landmark: u32,
    ) {
        self.px.push(px);
        self.id.push(id);
        self.landmark.push(landmark);
        self.first_frame.push(frame);
        self.first_px.push(px);
        self.first_bearing.push(bearing);
        self.age.push(0);
        self.flow.push([0.0, 0.0]);
    }

    pub fn count_landmarks(&self) -> usize {
        self.landmark.iter().filter(|&&l| l != CANDIDATE).count()
    }
}

/// The upper median (element `len / 2` in order) of `values`, reordering them; `None` when
/// empty.
pub(crate) fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    Some(*values.select_nth_unstable_by(mid, f64::total_cmp).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_the_arrays_aligned() {
        let mut t = Tracks::default();
        for i in 0..5 {
            t.push(
                i,
                [i as f32, 0.0],
                0,
                Vector3::z(),
                if i % 2 == 0 { CANDIDATE } else { i as u32 },
            );
        }
        t.retain(&[true, false, true, true, false]);
        assert_eq!(t.id, vec![0, 2, 3]);
        assert_eq!(t.px[2], [3.0, 0.0]);
        assert_eq!(t.landmark, vec![CANDIDATE, CANDIDATE, 3]);
        assert_eq!(t.count_landmarks(), 1);
    }
}
