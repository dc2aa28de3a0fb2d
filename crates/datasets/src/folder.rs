use std::path::Path;

use super::camera_source::camera_in;
use super::optional_files::{optional, optional_poses};
use super::sequence::{first_frame_size, list_images, read_times};
use super::{ImageSequence, Layout};
use crate::calibration::{Calibration, CALIBRATION_NAMES};
use crate::text::read_text;

use crate::IoError;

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
