//! The pose refinement on pixels works through every distorted camera model.

use monocle_camera::{presets, Camera, CameraModel};
use monocle_geometry::lie::so3_log;
use monocle_geometry::refine::{refine_pose, RefineParams};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Point3, Rotation3, Vector3};

fn direction(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

#[test]
fn cameras_drive_the_pose_refinement() {
    let cameras: [(Camera, f64); 3] = [
        (presets::euroc_cam0(), 1.0),
        (presets::realsense_t265_fisheye(), 1.5),
        (presets::vamr_exercise1(), 0.9),
    ];
    for (cam, theta_max) in cameras {
        let truth = CameraFromWorld::from_parts(
            Rotation3::from_euler_angles(0.1, -0.2, 0.05),
            Vector3::new(0.3, -0.1, 0.2),
        );
        let inv = truth.inverse();
        let pts: Vec<Point3<f64>> = (0..30)
            .map(|i| {
                let d = direction(
                    theta_max * 0.8 * ((i * 7 % 30) as f64 / 30.0),
                    i as f64 * 0.7,
                );
                inv.transform_point(&Point3::from(d * (3.0 + (i % 5) as f64)))
            })
            .collect();
        let px: Vec<Point2<f64>> = pts
            .iter()
            .map(|x| cam.project(&truth.transform_point(x)).unwrap())
            .collect();
        let start = CameraFromWorld::from_parts(
            Rotation3::from_euler_angles(0.11, -0.19, 0.06),
            Vector3::new(0.32, -0.12, 0.17),
        );
        let params = RefineParams {
            huber: Some(2.0),
            max_iterations: 50,
        };
        let r = refine_pose(&cam, &pts, &px, &start, &params).unwrap();
        let err = so3_log(&(r.pose.rotation().inverse() * truth.rotation())).norm();
        assert!(err < 1e-9, "{}: rotation error {err}", cam.describe());
    }
}
