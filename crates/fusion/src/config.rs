//! The `[odometry]` section: the camera's mounting on the vehicle and the noise models.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::FusionError;

/// How the camera sits on the vehicle, and how much each source is trusted.
///
/// The vehicle frame: x forward, y left, z up (REP 103). By default the camera is at the
/// vehicle origin looking forward, level: camera z = vehicle x, camera x = −vehicle y, camera
/// y = −vehicle z. The noise defaults match the simulated odometry of `monocle render
/// --odometry` (a car's wheel encoders: 2 % distance noise, a heading random walk of 0.2° per
/// frame and a heading drift of 0.1° per metre); set your own vehicle's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// Roll, pitch, yaw (degrees, about the vehicle's x, y, z) of the camera relative to the
    /// default forward-looking mounting; e.g. `[0, 10, 0]` for a camera pitched 10° down.
    pub mounting_rpy_deg: [f64; 3],
    /// The camera's position in the vehicle frame (metres).
    pub mounting_translation: [f64; 3],
    /// Standard deviation of that position in the ground plane (metres): how well the lever
    /// arm from the vehicle origin (the rear axle, the point that moves along its heading) to
    /// the camera is known. It matters only across odometry gaps, where a lever error `δl`
    /// puts the relative position off by `(R(Δθ) − I) δl` after a turn of `Δθ`.
    pub mounting_sigma: f64,
    /// Standard deviation of the odometry's distance per frame step, as a fraction of the step
    /// (wheel slip, tyre radius error).
    pub distance_noise: f64,
    /// Floor of that standard deviation (metres): encoder quantisation.
    pub distance_floor: f64,
    /// Standard deviation of the odometry's heading change per frame step (degrees).
    pub yaw_noise_deg: f64,
    /// Standard deviation of the odometry's heading error per metre driven (degrees): unequal
    /// wheel radii make the heading drift in proportion to distance.
    pub yaw_drift_deg_per_m: f64,
    /// Standard deviation of the visual translation per frame step, as a fraction of the step.
    pub vision_translation_noise: f64,
    /// Standard deviation of the visual heading change per frame step (degrees).
    pub vision_rotation_noise_deg: f64,
    /// Random walk of the visual log-scale, per square root of metre driven: how fast a
    /// monocular VO's scale drifts.
    pub scale_walk: f64,
    /// Distance (metres) driven with both sources before the scale is first estimated (and
    /// again after each re-initialisation of the VO); until then the filter coasts on odometry.
    pub init_distance: f64,
    /// Largest spacing of odometry samples (timestamp units) that still counts as covered;
    /// unset: five times the median spacing. Frames in a longer gap coast on vision.
    pub max_gap: Option<f64>,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            mounting_rpy_deg: [0.0; 3],
            mounting_translation: [0.0; 3],
            mounting_sigma: 0.5,
            distance_noise: 0.02,
            distance_floor: 0.002,
            yaw_noise_deg: 0.2,
            yaw_drift_deg_per_m: 0.1,
            vision_translation_noise: 0.05,
            vision_rotation_noise_deg: 0.05,
            scale_walk: 0.01,
            init_distance: 1.0,
            max_gap: None,
        }
    }
}

/// `vehicle_from_camera` of the default mounting: camera z = vehicle x, camera x = −vehicle y,
/// camera y = −vehicle z (its columns are the camera axes in the vehicle frame).
pub fn default_vehicle_from_camera() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, 0.0, 1.0, //
        -1.0, 0.0, 0.0, //
        0.0, -1.0, 0.0,
    ))
}

impl FusionConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), FusionError> {
        let bad = |key: &'static str, message: String| Err(FusionError::Invalid { key, message });
        for (key, v) in [
            ("distance_noise", self.distance_noise),
            ("distance_floor", self.distance_floor),
            ("yaw_noise_deg", self.yaw_noise_deg),
            ("yaw_drift_deg_per_m", self.yaw_drift_deg_per_m),
            ("vision_translation_noise", self.vision_translation_noise),
            ("vision_rotation_noise_deg", self.vision_rotation_noise_deg),
            ("scale_walk", self.scale_walk),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 1e3) {
                return bad(key, format!("must be positive and finite, got {v}"));
            }
        }
        if !(self.mounting_sigma.is_finite() && self.mounting_sigma >= 0.0) {
            return bad(
                "mounting_sigma",
                format!("must be finite and ≥ 0, got {}", self.mounting_sigma),
            );
        }
        if !(self.init_distance.is_finite() && self.init_distance > 0.0) {
            return bad(
                "init_distance",
                format!("must be positive, got {}", self.init_distance),
            );
        }
        if let Some(g) = self.max_gap {
            if !(g.is_finite() && g > 0.0) {
                return bad("max_gap", format!("must be positive, got {g}"));
            }
        }
        for (key, v) in [
            ("mounting_rpy_deg", self.mounting_rpy_deg),
            ("mounting_translation", self.mounting_translation),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return bad(key, format!("must be finite, got {v:?}"));
            }
        }
        Ok(())
    }

    /// The camera's orientation in the vehicle frame (`vehicle_from_camera`).
    pub fn vehicle_from_camera(&self) -> Rotation3<f64> {
        let [r, p, y] = self.mounting_rpy_deg.map(f64::to_radians);
        Rotation3::from_euler_angles(r, p, y) * default_vehicle_from_camera()
    }

    /// The camera's position in the vehicle frame.
    pub fn camera_in_vehicle(&self) -> Vector3<f64> {
        Vector3::from(self.mounting_translation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_mounting_looks_forward_level() {
        let r = FusionConfig::default().vehicle_from_camera();
        assert_eq!(r * Vector3::z(), Vector3::x());
        assert_eq!(r * Vector3::x(), -Vector3::y());
        assert_eq!(r * Vector3::y(), -Vector3::z());
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
        FusionConfig::default().validate().unwrap();
    }

    #[test]
    fn bad_values_name_their_key() {
        let c = FusionConfig {
            distance_noise: f64::NAN,
            ..FusionConfig::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("distance_noise"));
        let c = FusionConfig {
            max_gap: Some(-1.0),
            ..FusionConfig::default()
        };
        assert!(c.validate().unwrap_err().to_string().contains("max_gap"));
        let c = FusionConfig {
            mounting_sigma: -0.1,
            ..FusionConfig::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("mounting_sigma"));
    }
}
