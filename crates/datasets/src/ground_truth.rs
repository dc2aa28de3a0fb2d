//! Ground truth sampled at its own times (EuRoC at 200 Hz, TUM RGB-D at 100 Hz) brought to the
//! frames' times.

use std::path::{Path, PathBuf};

use monocle_geometry::WorldFromCamera;
use nalgebra::UnitQuaternion;

use monocle_io::trajectory::StampedPose;
use monocle_io::Timestamp;

/// The spacing of samples (seconds) above which two samples are a gap in the ground truth:
/// `floor` (the layout's), or 2.5 times the samples' median spacing for a reference sampled
/// more sparsely than that (one at the camera's rate: a TUM RGB-D `groundtruth.txt` with one
/// pose per frame at 20 Hz is spaced 0.05 s, and a missing sample doubles that).
pub(crate) fn gap_threshold(samples: &[StampedPose], floor: f64) -> f64 {
    floor.max(2.5 * median_spacing(samples))
}

/// The median spacing of the samples' times (seconds); 0 for fewer than two.
fn median_spacing(samples: &[StampedPose]) -> f64 {
    let Some(first) = samples.first() else {
        return 0.0;
    };
    let mut d: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].timestamp.since(&first.timestamp) - w[0].timestamp.since(&first.timestamp))
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// How far (seconds) a frame outside the samples' span may be from the first or last sample
/// and still take it: a fifth of their spacing, between a millisecond and evo's 10 ms.
fn end_tolerance(samples: &[StampedPose]) -> f64 {
    (0.2 * median_spacing(samples)).clamp(1e-3, 1e-2)
}

/// The pose at each of `times` (seconds since `origin`, in the samples' clock): interpolated
/// between the samples around it (positions linearly, rotations by slerp) when they are at
/// most `max_gap` apart, or the first or last sample within [`end_tolerance`]; `None` outside
/// the samples or in a gap. `samples` must be sorted by time. Times are taken relative to
/// `origin` exactly (`Timestamp::since`): absolute epoch seconds in an f64 are only good to a
/// quarter of a microsecond.
pub(crate) fn interpolate(
    samples: &[StampedPose],
    origin: &Timestamp,
    times: &[f64],
    max_gap: f64,
) -> Vec<Option<WorldFromCamera>> {
    let stamps: Vec<f64> = samples.iter().map(|s| s.timestamp.since(origin)).collect();
    let tolerance = end_tolerance(samples);
    times
        .iter()
        .map(|&t| {
            let k = stamps.partition_point(|&s| s < t);
            match (k.checked_sub(1), (k < stamps.len()).then_some(k)) {
                (Some(a), Some(b)) if stamps[b] - stamps[a] <= max_gap => {
                    let span = stamps[b] - stamps[a];
                    let w = if span > 0.0 {
                        (t - stamps[a]) / span
                    } else {
                        0.0
                    };
                    let (pa, pb) = (&samples[a].pose, &samples[b].pose);
                    let qa = UnitQuaternion::from_rotation_matrix(pa.rotation());
                    let qb = UnitQuaternion::from_rotation_matrix(pb.rotation());
                    let c = pa.translation() * (1.0 - w) + pb.translation() * w;
                    Some(WorldFromCamera::from_parts(
                        qa.slerp(&qb, w).to_rotation_matrix(),
                        c,
                    ))
                }
                (_, Some(b)) if (stamps[b] - t).abs() <= tolerance => Some(samples[b].pose),
                (Some(a), _) if (t - stamps[a]).abs() <= tolerance => Some(samples[a].pose),
                _ => None,
            }
        })
        .collect()
}

/// Attaches per-frame ground truth `at` (from `path`) to frames: the frames outside its span
/// are left out, with a warning, so that every frame posed is evaluated; a gap inside the span
/// drops the ground truth instead, with a warning.
pub(crate) fn attach(
    path: &Path,
    at: Vec<Option<WorldFromCamera>>,
    files: &mut Vec<PathBuf>,
    stamps: &mut Vec<Timestamp>,
    max_gap: f64,
    warnings: &mut Vec<String>,
) -> Option<(PathBuf, Vec<WorldFromCamera>)> {
    let first = at.iter().position(Option::is_some);
    let last = at.iter().rposition(Option::is_some);
    match (first, last) {
        (Some(a), Some(b)) if at[a..=b].iter().all(Option::is_some) => {
            if a > 0 || b + 1 < at.len() {
                warnings.push(format!(
                    "{}: frames {a}..{} of {} lie inside the ground truth; the {} outside it are left out (remove the ground truth to keep them)",
                    path.display(),
                    b + 1,
                    at.len(),
                    at.len() - (b + 1 - a)
                ));
                *files = files[a..=b].to_vec();
                *stamps = stamps[a..=b].to_vec();
            }
            Some((
                path.to_path_buf(),
                at[a..=b].iter().flatten().copied().collect(),
            ))
        }
        _ => {
            warnings.push(format!(
                "{}: has a gap of more than {max_gap} s among the frames, or covers none: no ground truth",
                path.display()
            ));
            None
        }
    }
}
