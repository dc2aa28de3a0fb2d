//! A rendered sequence written as a video folder: `clip.mkv` (lossless FFV1, gray, at the
//! sequence's frame rate, encoded by ffmpeg), `K.txt`, `poses.txt` and, for distorted cameras,
//! `camera.toml`.

use std::path::Path;

use monocle_camera::CameraModel;
use monocle_io::atomic::write_atomic;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::dataset::write_ffv1_video;
use monocle_io::trajectory::kitti_string;
use monocle_io::{Dataset, IoError};
use rayon::prelude::*;

use crate::{SimError, SimSequence};

/// Frames rendered in parallel before they are handed to the encoder, in order.
const BATCH: usize = 16;

impl SimSequence {
    /// Writes the video folder layout into `dir` (needs ffmpeg).
    pub fn write_video(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
        let k_txt = k_txt_string(&self.camera().intrinsics());
        write_atomic(&dir.join("K.txt"), k_txt.as_bytes())?;
        write_atomic(
            &dir.join("poses.txt"),
            kitti_string(self.poses()).as_bytes(),
        )?;
        if self.camera().is_distorted() {
            write_atomic(
                &dir.join("camera.toml"),
                camera_toml_string(&self.camera().distortion()).as_bytes(),
            )?;
        }
        let mut batch: std::collections::VecDeque<_> = Default::default();
        let mut next_index = 0;
        let mut failed = None;
        write_ffv1_video(
            &dir.join("clip.mkv"),
            self.camera().width(),
            self.camera().height(),
            self.config().fps,
            || {
                if batch.is_empty() && next_index < self.len() {
                    let end = (next_index + BATCH).min(self.len());
                    let rendered: Vec<_> = (next_index..end)
                        .into_par_iter()
                        .map(|i| self.render(i))
                        .collect();
                    next_index = end;
                    batch.extend(rendered);
                }
                match batch.pop_front()? {
                    Ok(img) => Some(Ok(img)),
                    Err(e) => {
                        failed = Some(e);
                        None
                    }
                }
            },
        )?;
        match failed {
            Some(e) => {
                // The encoder finished a clip cut short: do not leave it looking whole.
                let _ = std::fs::remove_file(dir.join("clip.mkv"));
                Err(e.into())
            }
            None => Ok(()),
        }
    }
}
