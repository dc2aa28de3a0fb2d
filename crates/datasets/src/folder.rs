use std::path::Path;

use crate::camera_source::camera_in;
use crate::optional_files::{optional, optional_poses};
use crate::sequence::{first_frame_size, list_images};
use crate::{ImageSequence, Layout};
use monocle_io::calibration::{Calibration, CALIBRATION_NAMES};
use monocle_io::text::read_text;
use monocle_io::timestamp::read_times;

use monocle_io::IoError;
use std::sync::atomic::{AtomicUsize, Ordering};

use monocle_camera::CameraModel;
use monocle_io::atomic::write_atomic;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::image_io::write_png;
use monocle_io::trajectory::kitti_string;

use crate::write::write_frames;
use crate::Dataset;

/// Opens `images/` + `K.txt` (+ optional `poses.txt`, `times.txt`, `camera.toml`). Instead of
/// `K.txt`, another tool's calibration file beside `images/` gives the camera (see
/// [`CALIBRATION_NAMES`]), and `given` (the user's `--camera`) overrides both.
pub fn open_image_folder(
    root: &Path,
    given: Option<&Calibration>,
) -> Result<ImageSequence, IoError> {
    let files = list_images(&root.join("images"), |_| true)?;
    let (w, h) = first_frame_size(&files)?;
    let k_path = root.join("K.txt");
    let sourced = camera_in(root, w, h, given)?.ok_or_else(|| {
        IoError::layout(
            &k_path,
            format!(
                "missing: an image folder needs K.txt beside images/, or a calibration file ({}), or --camera FILE",
                CALIBRATION_NAMES.join(", ")
            ),
        )
    })?;
    let layout = if given.is_none() && k_path.is_file() && read_text(&k_path)?.contains(',') {
        Layout::VamrParking
    } else {
        Layout::ImageFolder
    };
    Ok(ImageSequence::new(
        layout,
        files,
        sourced.camera,
        optional(root.join("times.txt"), read_times)?,
        optional_poses(root.join("poses.txt"))?,
    )?
    .with_camera_source(sourced.source))
}

/// Writes `dataset` in the image-folder layout: `images/NNNNNN.png`, `K.txt`, `poses.txt`
/// (KITTI, camera-to-world) when it has ground truth, `times.txt` when it has timestamps and,
/// for a distorted camera, `camera.toml`. Into a folder written before, it replaces what it
/// writes and removes what would otherwise be read with it (frames past the new last one, a
/// `camera.toml` the new camera does not have). `progress(frames written)` is called along the
/// way.
pub fn write_image_folder(
    dataset: &dyn Dataset,
    dir: &Path,
    progress: impl Fn(usize) + Sync,
) -> Result<(), IoError> {
    let images = dir.join("images");
    std::fs::create_dir_all(&images).map_err(|e| IoError::file(&images, e))?;
    let write = |path: &Path, text: String| write_atomic(path, text.as_bytes());
    remove_stale_frames(&images, dataset.len())?;
    let camera = dataset.camera();
    write(&dir.join("K.txt"), k_txt_string(&camera.intrinsics()))?;
    if let Some(poses) = dataset.ground_truth() {
        write(&dir.join("poses.txt"), kitti_string(poses))?;
    }
    if dataset.has_timestamps() {
        let times = dataset.timestamps().iter().map(|t| format!("{t}\n"));
        write(&dir.join("times.txt"), times.collect())?;
    }
    let toml = dir.join("camera.toml");
    if camera.is_distorted() {
        write(&toml, camera_toml_string(&camera.distortion()))?;
    } else if toml.exists() {
        std::fs::remove_file(&toml).map_err(|e| IoError::file(&toml, e))?;
    }
    let done = AtomicUsize::new(0);
    write_frames(dataset, |i, image| {
        write_png(&images.join(format!("{i:06}.png")), image)?;
        progress(done.fetch_add(1, Ordering::Relaxed) + 1);
        Ok(())
    })
}

/// Removes `NNNNNN.png` frames at index `frames` or above, left by a longer earlier write
/// into the same folder (they would become frames of this dataset).
fn remove_stale_frames(images: &Path, frames: usize) -> Result<(), IoError> {
    let entries = std::fs::read_dir(images).map_err(|e| IoError::file(images, e))?;
    for entry in entries {
        let path = entry.map_err(|e| IoError::file(images, e))?.path();
        let index = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".png"))
            .and_then(|n| n.parse::<usize>().ok());
        if index.is_some_and(|i| i >= frames) {
            std::fs::remove_file(&path).map_err(|e| IoError::file(&path, e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod round_trip_tests {
    use monocle_camera::Distortion;

    use crate::round_trip::{assert_round_trip, radial_tangential, Keeps};
    use crate::Layout;

    #[test]
    fn an_image_folder_reads_back_what_was_written() {
        for distortion in [Distortion::None, radial_tangential()] {
            let keeps = Keeps {
                layout: Layout::ImageFolder,
                ground_truth: true,
            };
            assert_round_trip(distortion, "seq", keeps, |d, dir| {
                super::write_image_folder(d, dir, |_| {})
            });
        }
    }
}
