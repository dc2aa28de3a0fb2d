//! Bundle-adjustment problems in the BAL text format from a rendered sequence: points sampled
//! on the scene's surfaces, observed by every frame that sees them unoccluded.

use std::fmt::Write;

use monocle_camera::CameraModel;
use monocle_datasets::Dataset;
use monocle_geometry::lie::so3_log;
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};

use crate::sequence::{SimError, SimSequence};

impl SimSequence {
    /// The BAL text of a bundle-adjustment problem over this sequence's exact poses:
    /// `num_points` points where rays through random pixels of random frames meet the scene,
    /// each observed (with Gaussian noise of `noise_px` pixels) by every frame in whose image
    /// it projects and from which it is not occluded. BAL cameras look down −z with the
    /// pixel origin at the principal point and y up, so each pose is turned by π about x;
    /// intrinsics are `f = fx`, `k1 = k2 = 0` (pinhole sequences only).
    pub fn bal_text(
        &self,
        num_points: usize,
        noise_px: f64,
        seed: u64,
    ) -> Result<String, SimError> {
        let camera = self.camera();
        if camera.is_distorted() {
            return Err(SimError::InvalidConfig(
                "BAL export needs a pinhole camera".into(),
            ));
        }
        let k = camera.intrinsics();
        if (k.fx - k.fy).abs() > 1e-9 * k.fx {
            return Err(SimError::InvalidConfig("BAL export needs fx = fy".into()));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (w, h) = (camera.width() as f64, camera.height() as f64);
        let all: Vec<u32> = (0..self.scene().boxes.len() as u32).collect();
        let poses = self.poses();
        // Points on surfaces seen from a random frame.
        let mut points = Vec::with_capacity(num_points);
        let mut attempts = 0;
        while points.len() < num_points && attempts < 20 * num_points {
            attempts += 1;
            let f = rng.random_range(0..poses.len());
            let px = Point2::new(
                rng.random_range(0.0..w - 1.0),
                rng.random_range(0.0..h - 1.0),
            );
            let Some(ray) = camera.unproject(&px) else {
                continue;
            };
            let d = poses[f].transform_vector(&ray.into_inner());
            let o = poses[f].centre();
            if let Some(hit) = self.scene().intersect(&o, &d, &all) {
                // The room's far walls make poorly conditioned points: keep the near scene.
                if hit.t < 60.0 {
                    points.push(o + d * hit.t);
                }
            }
        }
        let gauss = |rng: &mut rand_chacha::ChaCha8Rng| -> f64 {
            let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let mut observations = String::new();
        let mut count = 0;
        for (j, x) in points.iter().enumerate() {
            for (i, pose) in poses.iter().enumerate() {
                let cam_from_world = pose.inverse();
                let pc = cam_from_world.transform_point(x);
                let Some(px) = camera.project(&pc) else {
                    continue;
                };
                if px.x < 0.0 || px.y < 0.0 || px.x > w - 1.0 || px.y > h - 1.0 {
                    continue;
                }
                // Visible if nothing is hit before the point along the ray.
                let o = pose.centre();
                let dist = (x - o).norm();
                let visible = self
                    .scene()
                    .intersect(&o, &((x - o) / dist), &all)
                    .is_none_or(|hit| hit.t > dist * (1.0 - 1e-6));
                if !visible {
                    continue;
                }
                let (u, v) = (
                    px.x - k.cx + noise_px * gauss(&mut rng),
                    -(px.y - k.cy) + noise_px * gauss(&mut rng),
                );
                let _ = writeln!(observations, "{i} {j} {u} {v}");
                count += 1;
            }
        }
        let mut s = format!("{} {} {}\n", poses.len(), points.len(), count);
        s += &observations;
        let flip = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        for pose in poses {
            let c = pose.inverse();
            let (r, t) = (flip * c.rotation(), flip * c.translation());
            let wv = so3_log(&r);
            for v in [wv.x, wv.y, wv.z, t.x, t.y, t.z, k.fx, 0.0, 0.0] {
                let _ = writeln!(s, "{v}");
            }
        }
        for x in &points {
            let p: Point3<f64> = *x;
            let _ = writeln!(s, "{}\n{}\n{}", p.x, p.y, p.z);
        }
        Ok(s)
    }
}
