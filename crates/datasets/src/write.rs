//! What every layout writer shares: frames written in parallel, and times since the first frame.

use image::GrayImage;
use monocle_io::IoError;
use rayon::prelude::*;

use crate::Dataset;

/// Writes every frame of `dataset` with `write(index, image)`, frames in parallel (encoding a
/// PNG takes longer than reading or rendering one).
pub(crate) fn write_frames(
    dataset: &dyn Dataset,
    write: impl Fn(usize, &GrayImage) -> Result<(), IoError> + Sync,
) -> Result<(), IoError> {
    (0..dataset.len())
        .into_par_iter()
        .try_for_each(|i| write(i, &dataset.frame(i)?.image))
}

/// Each frame's time in seconds since the first frame's.
pub(crate) fn seconds_since_first(dataset: &dyn Dataset) -> Vec<f64> {
    let stamps = dataset.timestamps();
    let first = stamps.first().map_or(0.0, |t| t.value());
    stamps.iter().map(|t| t.value() - first).collect()
}
