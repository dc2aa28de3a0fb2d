//! A rendered sequence written in the EuRoC / ASL layout, so that the EuRoC reader is tested
//! end to end without real data: `mav0/cam0/{data/<ns>.png, data.csv, sensor.yaml}` and the
//! body's ground truth in `mav0/state_groundtruth_estimate0/data.csv`.

use std::fmt::Write as _;
use std::path::Path;

use monocle_camera::{CameraModel, Distortion};
use monocle_geometry::WorldFromCamera;
use monocle_io::atomic::write_atomic;
use monocle_io::image_io::write_png;
use monocle_io::{Dataset, IoError};
use nalgebra::UnitQuaternion;
use rayon::prelude::*;

use crate::{SimError, SimSequence};

/// The first frame's timestamp (ns): a EuRoC-sized epoch, beyond what an f64 holds exactly.
pub const EUROC_FIRST_STAMP_NS: u64 = 1_403_636_579_763_555_584;

impl SimSequence {
    /// Writes the EuRoC layout into `dir`, with `body_from_camera` as `T_BS` (the ground truth
    /// is the body's pose, `T_W_B = T_W_C · T_BS⁻¹`). The VAMR radial model has no EuRoC
    /// form: an error.
    pub fn write_euroc(
        &self,
        dir: &Path,
        body_from_camera: &WorldFromCamera,
    ) -> Result<(), SimError> {
        let (model, coefficients) = match self.camera().distortion() {
            Distortion::None => ("radial-tangential", vec![0.0; 4]),
            Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
                ("radial-tangential", vec![k1, k2, p1, p2, k3])
            }
            Distortion::KannalaBrandt { k1, k2, k3, k4 } => ("equidistant", vec![k1, k2, k3, k4]),
            Distortion::VamrRadial { .. } | Distortion::Fov { .. } => {
                return Err(SimError::InvalidConfig(
                    "the VAMR radial and FOV models have no EuRoC form".into(),
                ))
            }
        };
        let cam = dir.join("mav0/cam0");
        let data = cam.join("data");
        let gt_dir = dir.join("mav0/state_groundtruth_estimate0");
        for d in [&data, &gt_dir] {
            std::fs::create_dir_all(d).map_err(|e| IoError::file(d, e))?;
        }
        let stamps: Vec<u64> = self
            .timestamps()
            .iter()
            .map(|t| EUROC_FIRST_STAMP_NS + (t.value() * 1e9).round() as u64)
            .collect();
        let k = self.camera().intrinsics();
        let m = body_from_camera.isometry().to_homogeneous();
        let join = |v: &[f64]| {
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let t_bs: Vec<f64> = (0..4)
            .flat_map(|r| (0..4).map(move |c| (r, c)))
            .map(|(r, c)| m[(r, c)])
            .collect();
        let fps = if stamps.len() > 1 {
            1e9 / (stamps[1] - stamps[0]) as f64
        } else {
            20.0
        };
        let yaml = format!(
            "%YAML:1.0\nsensor_type: camera\ncomment: rendered by monocle\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{}]\nrate_hz: {}\nresolution: [{}, {}]\ncamera_model: pinhole\nintrinsics: [{}, {}, {}, {}]\ndistortion_model: {model}\ndistortion_coefficients: [{}]\n",
            join(&t_bs),
            fps.round(),
            self.camera().width(),
            self.camera().height(),
            k.fx,
            k.fy,
            k.cx,
            k.cy,
            join(&coefficients)
        );
        write_atomic(&cam.join("sensor.yaml"), yaml.as_bytes())?;
        let mut csv = String::from("#timestamp [ns],filename\n");
        let mut gt = String::from(
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n",
        );
        let camera_from_body = body_from_camera.inverse();
        for (stamp, pose) in stamps.iter().zip(self.poses()) {
            let _ = writeln!(csv, "{stamp},{stamp}.png");
            let body: WorldFromCamera = (*pose * camera_from_body).cast();
            let (t, q) = (
                body.translation(),
                UnitQuaternion::from_rotation_matrix(body.rotation()),
            );
            let _ = writeln!(
                gt,
                "{stamp},{},{},{},{},{},{},{}",
                t.x, t.y, t.z, q.w, q.i, q.j, q.k
            );
        }
        write_atomic(&cam.join("data.csv"), csv.as_bytes())?;
        write_atomic(&gt_dir.join("data.csv"), gt.as_bytes())?;
        stamps
            .par_iter()
            .enumerate()
            .try_for_each(|(i, stamp)| -> Result<(), SimError> {
                write_png(&data.join(format!("{stamp}.png")), &self.render(i)?)?;
                Ok(())
            })
    }
}
