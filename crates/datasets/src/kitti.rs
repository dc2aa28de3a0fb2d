use std::path::Path;

use crate::optional_files::{optional, optional_poses};
use crate::sequence::{first_frame_size, list_images};
use crate::{ImageSequence, Layout};
use monocle_camera::Camera;
use monocle_io::calibration::read_kitti_calib;
use monocle_io::timestamp::read_times;

use monocle_io::IoError;

/// Opens a KITTI odometry sequence folder (`sequences/NN`): left grayscale camera `image_0/`,
/// intrinsics from `P0` in `calib.txt`, `times.txt`, and ground truth from `../../poses/NN.txt`
/// (the official layout) or `poses.txt` in the sequence folder.
pub fn open_kitti(seq: &Path) -> Result<ImageSequence, IoError> {
    let intrinsics = read_kitti_calib(&seq.join("calib.txt"))?;
    let files = list_images(&seq.join("image_0"), |_| true)?;
    let (w, h) = first_frame_size(&files)?;
    let camera = Camera::pinhole(w, h, intrinsics)?;
    let name = seq
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().to_string()));
    let official = name.and_then(|n| {
        let p = seq
            .join("..")
            .join("..")
            .join("poses")
            .join(format!("{n}.txt"));
        p.is_file().then_some(p)
    });
    let poses = official.unwrap_or_else(|| seq.join("poses.txt"));
    Ok(ImageSequence::new(
        Layout::Kitti,
        files,
        camera,
        optional(seq.join("times.txt"), read_times)?,
        optional_poses(poses)?,
    )?
    .with_camera_source("calib.txt (P0)"))
}
