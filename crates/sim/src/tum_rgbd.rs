//! A rendered sequence written in the TUM RGB-D layout (`rgb.txt`, `rgb/<t>.png`,
//! `groundtruth.txt`, and a `K.txt` beside `rgb.txt` since the layout holds no intrinsics).

use std::fmt::Write as _;
use std::path::Path;

use monocle_camera::{CameraModel, Distortion};
use monocle_io::atomic::write_atomic;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::image_io::write_png;
use monocle_io::trajectory::{tum_string, StampedPose};
use monocle_io::{Dataset, IoError, Timestamp};
use rayon::prelude::*;

use crate::{SimError, SimSequence};

/// The first frame's time (seconds), as in the benchmark's sequences.
const FIRST_STAMP_S: f64 = 1_305_031_102.0;

impl SimSequence {
    /// Writes the TUM RGB-D layout into `dir`.
    pub fn write_tum_rgbd(&self, dir: &Path) -> Result<(), SimError> {
        let rgb = dir.join("rgb");
        std::fs::create_dir_all(&rgb).map_err(|e| IoError::file(&rgb, e))?;
        // Microsecond stamps written with six decimals, as the benchmark writes them.
        let stamps: Vec<String> = self
            .timestamps()
            .iter()
            .map(|t| format!("{:.6}", FIRST_STAMP_S + t.value()))
            .collect();
        let mut list =
            String::from("# color images\n# file: rendered by monocle\n# timestamp filename\n");
        for s in &stamps {
            let _ = writeln!(list, "{s} rgb/{s}.png");
        }
        write_atomic(&dir.join("rgb.txt"), list.as_bytes())?;
        let poses: Vec<StampedPose> = stamps
            .iter()
            .zip(self.poses())
            .map(|(s, p)| StampedPose {
                timestamp: Timestamp::parse(s).expect("a formatted number is a decimal"),
                pose: *p,
            })
            .collect();
        let gt = format!(
            "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n{}",
            tum_string(&poses)
        );
        write_atomic(&dir.join("groundtruth.txt"), gt.as_bytes())?;
        let k_txt = k_txt_string(&self.camera().intrinsics());
        write_atomic(&dir.join("K.txt"), k_txt.as_bytes())?;
        if self.camera().distortion() != Distortion::None {
            write_atomic(
                &dir.join("camera.toml"),
                camera_toml_string(&self.camera().distortion()).as_bytes(),
            )?;
        }
        stamps
            .par_iter()
            .enumerate()
            .try_for_each(|(i, s)| -> Result<(), SimError> {
                write_png(&rgb.join(format!("{s}.png")), &self.render(i)?)?;
                Ok(())
            })
    }
}
