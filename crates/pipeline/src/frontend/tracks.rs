//! The track store: every live track, struct-of-arrays so that KLT reads the pixels as one
//! contiguous slice. Keypoints carry a landmark of the backend's map (the state's P and X);
//! candidates carry their first observation and the frame it was made in (C, F and T).

use nalgebra::Vector3;

use crate::support::retain_by;

/// Keeps the `stride`-long chunks of `v` where `keep`, in order.
fn retain_chunks(v: &mut Vec<f32>, stride: usize, keep: &[bool]) {
    if stride == 0 {
        return;
    }
    let mut w = 0;
    for (i, &k) in keep.iter().enumerate() {
        if k {
            if w != i {
                v.copy_within(i * stride..(i + 1) * stride, w * stride);
            }
            w += 1;
        }
    }
    v.truncate(w * stride);
}

/// Marks a track without a landmark: a candidate.
pub(crate) const CANDIDATE: u32 = u32::MAX;

/// Every live track. Ids grow monotonically and order is kept under removal, so each array is
/// sorted by id.
#[derive(Debug, Default, Clone)]
pub(crate) struct Tracks {
    /// Current pixel.
    pub px: Vec<[f32; 2]>,
    /// Unit bearing of the current pixel, in the current camera's frame.
    pub bearing: Vec<Vector3<f64>>,
    /// Track id, unique over the run.
    pub id: Vec<u64>,
    /// Landmark index in the backend's map, or [`CANDIDATE`].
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
    /// Whether the track holds a template patch (in [`Self::patches`]) to be re-aligned
    /// against.
    pub has_patch: Vec<bool>,
    /// The affine warp of the template onto the current pixel (row-major 2x2).
    pub warp: Vec<[f32; 4]>,
    /// Template patches, `patch_len` values per track (none when `patch_len` is 0).
    pub patches: Vec<f32>,
    /// Values per template patch; 0 keeps none.
    pub patch_len: usize,
}

/// What the backend asks of the track store after consuming a frame's observations: landmarks
/// for tracks (promotions) and tracks to drop (outliers, failed promotions, thinning).
#[derive(Debug, Default, Clone, PartialEq)]
pub(crate) struct TrackChanges {
    /// `(track slot, landmark)`: the track becomes a keypoint of that landmark.
    pub promoted: Vec<(usize, u32)>,
    /// `keep[slot]`; empty keeps every track.
    pub keep: Vec<bool>,
}

impl TrackChanges {
    /// Drops the tracks where `keep` is false.
    pub fn keep(keep: Vec<bool>) -> Self {
        Self {
            promoted: Vec::new(),
            keep,
        }
    }
}

impl Tracks {
    pub fn len(&self) -> usize {
        self.px.len()
    }

    pub fn clear(&mut self) {
        self.px.clear();
        self.bearing.clear();
        self.id.clear();
        self.landmark.clear();
        self.first_frame.clear();
        self.first_px.clear();
        self.first_bearing.clear();
        self.age.clear();
        self.flow.clear();
        self.has_patch.clear();
        self.warp.clear();
        self.patches.clear();
    }

    /// Keeps the tracks where `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        debug_assert_eq!(keep.len(), self.len());
        retain_by(&mut self.px, keep);
        retain_by(&mut self.bearing, keep);
        retain_by(&mut self.id, keep);
        retain_by(&mut self.landmark, keep);
        retain_by(&mut self.first_frame, keep);
        retain_by(&mut self.first_px, keep);
        retain_by(&mut self.first_bearing, keep);
        retain_by(&mut self.age, keep);
        retain_by(&mut self.flow, keep);
        retain_by(&mut self.has_patch, keep);
        retain_by(&mut self.warp, keep);
        retain_chunks(&mut self.patches, self.patch_len, keep);
    }

    /// The template patch of track `i`.
    pub fn patch(&self, i: usize) -> &[f32] {
        let n = self.patch_len;
        &self.patches[i * n..(i + 1) * n]
    }

    /// The template patch of track `i`, to fill.
    pub fn patch_mut(&mut self, i: usize) -> &mut [f32] {
        let n = self.patch_len;
        &mut self.patches[i * n..(i + 1) * n]
    }

    /// Applies the backend's changes: landmarks first (slots refer to the store before any
    /// removal), then removals.
    pub fn apply(&mut self, changes: &TrackChanges) {
        for &(slot, landmark) in &changes.promoted {
            self.landmark[slot] = landmark;
        }
        if !changes.keep.is_empty() {
            self.retain(&changes.keep);
        }
    }

    /// Appends a new candidate, first seen now.
    pub fn push(&mut self, id: u64, px: [f32; 2], frame: usize, bearing: Vector3<f64>) {
        self.px.push(px);
        self.bearing.push(bearing);
        self.id.push(id);
        self.landmark.push(CANDIDATE);
        self.first_frame.push(frame);
        self.first_px.push(px);
        self.first_bearing.push(bearing);
        self.age.push(0);
        self.flow.push([0.0, 0.0]);
        self.has_patch.push(false);
        self.warp.push(monocle_tracking::affine::IDENTITY);
        self.patches
            .resize(self.patches.len() + self.patch_len, 0.0);
    }

    pub fn count_landmarks(&self) -> usize {
        self.landmark.iter().filter(|&&l| l != CANDIDATE).count()
    }

    pub fn count_candidates(&self) -> usize {
        self.len() - self.count_landmarks()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_the_arrays_aligned() {
        let mut t = Tracks::default();
        for i in 0..5 {
            t.push(i, [i as f32, 0.0], 0, Vector3::z());
        }
        t.apply(&TrackChanges {
            promoted: vec![(1, 1), (3, 3)],
            keep: vec![true, false, true, true, false],
        });
        assert_eq!(t.id, vec![0, 2, 3]);
        assert_eq!(t.px[2], [3.0, 0.0]);
        assert_eq!(t.landmark, vec![CANDIDATE, CANDIDATE, 3]);
        assert_eq!(t.count_landmarks(), 1);
        assert_eq!(t.count_candidates(), 2);
    }
}
