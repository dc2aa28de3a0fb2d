//! A rendered sequence written in the TUM mono VO layout (DSO's format): `images/<id>.png`,
//! `times.txt` (`id time exposure`) and `camera.txt` (absolute units, no rectification).

use std::fmt::Write as _;
use std::path::Path;

use monocle_camera::{CameraModel, Distortion};
use monocle_io::atomic::write_atomic;
use monocle_io::image_io::write_png;
use monocle_io::{Dataset, IoError};
use rayon::prelude::*;

use crate::{SimError, SimSequence};

/// The exposure written for every frame (milliseconds; the renderer has none, monocle reads
/// none).
const EXPOSURE_MS: &str = "10.0";

impl SimSequence {
    /// The first line of a TUM mono `camera.txt` for this camera.
    fn camera_txt_line(&self) -> Result<String, SimError> {
        let k = self.camera().intrinsics();
        let base = format!("{} {} {} {}", k.fx, k.fy, k.cx, k.cy);
        Ok(match self.camera().distortion() {
            Distortion::None => format!("Pinhole {base} 0"),
            Distortion::Fov { omega } => format!("FOV {base} {omega}"),
            Distortion::RadialTangential {
                k1,
                k2,
                p1,
                p2,
                k3: 0.0,
            } => {
                format!("RadTan {base} {k1} {k2} {p1} {p2}")
            }
            Distortion::KannalaBrandt { k1, k2, k3, k4 } => {
                format!("KannalaBrandt {base} {k1} {k2} {k3} {k4}")
            }
            d => {
                return Err(SimError::InvalidConfig(format!(
                    "the TUM mono camera.txt cannot hold the {d:?} model (pinhole, FOV, radial-tangential without k3, Kannala-Brandt)"
                )))
            }
        })
    }

    /// Writes the TUM mono VO layout into `dir`.
    pub fn write_tum_mono(&self, dir: &Path) -> Result<(), SimError> {
        let camera = format!(
            "{}\n{} {}\nnone\n{} {}\n",
            self.camera_txt_line()?,
            self.camera().width(),
            self.camera().height(),
            self.camera().width(),
            self.camera().height()
        );
        let images = dir.join("images");
        std::fs::create_dir_all(&images).map_err(|e| IoError::file(&images, e))?;
        write_atomic(&dir.join("camera.txt"), camera.as_bytes())?;
        let mut times = String::new();
        for (i, t) in self.timestamps().iter().enumerate() {
            let _ = writeln!(times, "{i:05} {t} {EXPOSURE_MS}");
        }
        write_atomic(&dir.join("times.txt"), times.as_bytes())?;
        (0..self.len())
            .into_par_iter()
            .try_for_each(|i| -> Result<(), SimError> {
                write_png(&images.join(format!("{i:05}.png")), &self.render(i)?)?;
                Ok(())
            })
    }
}
