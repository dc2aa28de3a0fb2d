use std::path::{Path, PathBuf};

use crate::sequence::{first_frame_size, list_images};
use crate::{ImageSequence, Layout};
use monocle_camera::presets::MALAGA_EXTRACT_INTRINSICS;
use monocle_camera::Camera;

use monocle_io::{IoError, Timestamp};

fn is_images_dir(p: &Path) -> bool {
    p.is_dir()
        && p.file_name()
            .map(|n| {
                let n = n.to_string_lossy();
                n.starts_with("malaga-urban-dataset-extract") && n.ends_with("_Images")
            })
            .unwrap_or(false)
}

fn images_dir(root: &Path) -> Option<PathBuf> {
    if is_images_dir(root) {
        return Some(root.to_path_buf());
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_images_dir(p))
        .collect();
    dirs.sort();
    dirs.into_iter().next()
}

pub(super) fn looks_like_malaga(root: &Path) -> bool {
    images_dir(root).is_some()
}

/// The timestamp in a Malaga file name, `img_CAMERA1_1261229981.580023_left.jpg`.
fn timestamp_of(path: &Path) -> Option<Timestamp> {
    let stem = path.file_stem()?.to_string_lossy().to_string();
    let mut parts = stem.rsplit('_');
    parts.next()?; // "left"
    Timestamp::parse(parts.next()?)
}

/// Opens the Malaga extract (left images only) with the published rectified intrinsics ([`MALAGA_EXTRACT_INTRINSICS`]); it has no ground
/// truth (the extract ships GPS only).
pub fn open_malaga(root: &Path) -> Result<ImageSequence, IoError> {
    let dir = images_dir(root)
        .ok_or_else(|| IoError::layout(root, "no malaga-urban-dataset-extract-*_Images folder"))?;
    let files = list_images(&dir, |name| {
        name.ends_with("_left.jpg") || name.ends_with("_left.png")
    })?;
    let (w, h) = first_frame_size(&files)?;
    let camera = Camera::pinhole(w, h, MALAGA_EXTRACT_INTRINSICS)?;
    let stamps: Option<Vec<Timestamp>> = files.files.iter().map(|f| timestamp_of(f)).collect();
    Ok(ImageSequence::new(
        Layout::Malaga,
        files,
        camera,
        stamps.map(|t| (dir.clone(), t)),
        None,
    )?
    .with_camera_source("the published rectified intrinsics of the extract"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_come_from_file_names() {
        let p = Path::new("img_CAMERA1_1261229981.580023_left.jpg");
        assert_eq!(timestamp_of(p).unwrap().as_str(), "1261229981.580023");
        assert_eq!(timestamp_of(Path::new("frame.jpg")), None);
    }
}
