use std::path::Path;

use super::sequence::{first_frame_size, list_images, optional, optional_poses, read_times};
use super::{ImageSequence, Layout};
use crate::calib::{read_camera_toml, read_k_txt, read_text};
use monocle_camera::{Camera, Distortion};

use crate::IoError;

/// Opens `images/` + `K.txt` (+ optional `poses.txt`, `times.txt`, `camera.toml`).
pub fn open_image_folder(root: &Path) -> Result<ImageSequence, IoError> {
    let k_path = root.join("K.txt");
    if !k_path.is_file() {
        return Err(IoError::layout(
            &k_path,
            "missing: an image folder needs K.txt beside images/",
        ));
    }
    let intrinsics = read_k_txt(&k_path)?;
    let layout = if read_text(&k_path)?.contains(',') {
        Layout::VamrParking
    } else {
        Layout::ImageFolder
    };
    let distortion = optional(root.join("camera.toml"), read_camera_toml)?
        .map(|(_, d)| d)
        .unwrap_or(Distortion::None);
    let files = list_images(&root.join("images"), |_| true)?;
    let (w, h) = first_frame_size(&files)?;
    let camera = Camera::new(w, h, intrinsics, distortion)?;
    ImageSequence::new(
        layout,
        files,
        camera,
        optional(root.join("times.txt"), read_times)?,
        optional_poses(root.join("poses.txt"))?,
    )
}
