//! Every tunable of the pipeline in one TOML-backed struct. Defaults follow the ranges of seed
//! s000's table 1; unknown keys and out-of-range values are errors that name the key.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// Histogram equalisation before detection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Equalize {
    /// None.
    None,
    /// Global histogram equalisation.
    Global,
    /// CLAHE on an 8x8 grid.
    Clahe,
}

/// Corner detection (grid-localized Harris).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureConfig {
    /// Grid rows (s000: 3–5).
    pub rows: u32,
    /// Grid columns (s000: 3–5).
    pub cols: u32,
    /// Corners per cell (s000: 30–45).
    pub per_cell: u32,
    /// Non-maxima suppression radius, pixels (s000: 4–10).
    pub nms_radius: f32,
    /// Minimum response relative to the cell's best (s000: 0.01).
    pub min_quality: f32,
    /// Minimum distance of new candidates to tracked points, pixels (s000: 2–5).
    pub min_distance: f32,
    /// Harris κ.
    pub kappa: f32,
    /// Equalisation before detection.
    pub equalize: Equalize,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            rows: 4,
            cols: 5,
            per_cell: 40,
            nms_radius: 7.0,
            min_quality: 0.01,
            min_distance: 5.0,
            kappa: 0.04,
            equalize: Equalize::Clahe,
        }
    }
}

/// KLT tracking.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Window side, pixels, odd (s000 block size: 25–35; 21 is OpenCV's default).
    pub window: u32,
    /// Pyramid levels.
    pub levels: u32,
    /// Iterations per level.
    pub max_iterations: u32,
    /// Convergence threshold on the update, pixels.
    pub epsilon: f32,
    /// Forward–backward rejection threshold, pixels (s000: 2.7–3).
    pub max_forward_backward: f32,
    /// Pyramid levels of the forward–backward check's backward pass (0 = all; it starts at
    /// the original point, so one level suffices for a good track).
    pub backward_levels: u32,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            window: 21,
            levels: 3,
            max_iterations: 15,
            epsilon: 0.03,
            max_forward_backward: 0.5,
            backward_levels: 1,
        }
    }
}

/// Bootstrap with automatic keyframe selection (s000 algorithm 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BootstrapConfig {
    /// Accept the second keyframe when baseline / median depth exceeds this (s000: 0.05).
    pub min_baseline_ratio: f64,
    /// Minimum essential-matrix inliers.
    pub min_inliers: usize,
    /// Essential RANSAC threshold, pixels.
    pub ransac_threshold: f64,
    /// Essential RANSAC iteration cap.
    pub ransac_iterations: usize,
    /// Landmarks deeper than this × the median depth are dropped (s000: 7).
    pub max_depth_factor: f64,
    /// Give up on a reference frame after this many frames and take a later one.
    pub max_frames: usize,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            min_baseline_ratio: 0.05,
            min_inliers: 50,
            ransac_threshold: 1.0,
            ransac_iterations: 2000,
            max_depth_factor: 7.0,
            max_frames: 30,
        }
    }
}

/// Localisation: P3P RANSAC and refinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalisationConfig {
    /// Inlier threshold, pixels (s000: 3.5–10).
    pub ransac_threshold: f64,
    /// Iteration cap (s000: 1k–3k).
    pub ransac_iterations: usize,
    /// Below this many inliers, tracking is lost and the pipeline re-bootstraps.
    pub min_inliers: usize,
    /// Huber threshold of the nonlinear refinement, pixels.
    pub huber: f64,
}

impl Default for LocalisationConfig {
    fn default() -> Self {
        Self {
            ransac_threshold: 2.0,
            ransac_iterations: 1000,
            min_inliers: 20,
            huber: 1.0,
        }
    }
}

/// Mapping: candidate promotion and landmark management.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MappingConfig {
    /// Promote a candidate when its bearing angle exceeds this, degrees (s000: 1.5–5).
    pub min_bearing_angle_deg: f64,
    /// Or when it has been tracked for this many frames (s000: 8–10) …
    pub promote_age: usize,
    /// … and moved this many pixels (s000: 35).
    pub promote_pixels: f64,
    /// Reject new landmarks with a larger reprojection error, pixels.
    pub max_reprojection: f64,
    /// Reject new landmarks deeper than this × the median landmark depth (s000: 7).
    pub max_depth_factor: f64,
    /// Landmark cap; above it, landmarks are thinned by radius (s000: 500–1000).
    pub max_landmarks: usize,
    /// Thinning radius, pixels.
    pub thinning_radius: f32,
    /// Candidate cap.
    pub max_candidates: usize,
}

impl Default for MappingConfig {
    fn default() -> Self {
        Self {
            min_bearing_angle_deg: 2.0,
            promote_age: 8,
            promote_pixels: 35.0,
            max_reprojection: 2.0,
            max_depth_factor: 20.0,
            max_landmarks: 800,
            thinning_radius: 8.0,
            max_candidates: 1500,
        }
    }
}

/// Keyframe selection: the frames that enter the bundle-adjustment window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KeyframeConfig {
    /// A frame becomes a keyframe when the median parallax of its landmarks since the last
    /// keyframe exceeds this, degrees …
    pub parallax_deg: f64,
    /// … or when fewer than this fraction of the last keyframe's keypoints are still tracked …
    pub min_tracked_fraction: f64,
    /// … or after this many frames.
    pub max_interval: usize,
}

impl Default for KeyframeConfig {
    fn default() -> Self {
        Self {
            parallax_deg: 5.0,
            min_tracked_fraction: 0.8,
            max_interval: 20,
        }
    }
}

/// Windowed bundle adjustment over keyframes (s000 §4.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaConfig {
    /// Run windowed BA at all.
    pub enabled: bool,
    /// Every this many keyframes.
    pub period: usize,
    /// Over the last this many keyframes (s000: 12–20 frames).
    pub window: usize,
    /// The oldest this many poses of the window stay fixed (s000: 2).
    pub fixed: usize,
    /// Levenberg–Marquardt iterations (s000: 15–20).
    pub max_iterations: usize,
    /// Huber threshold, pixels.
    pub huber: f64,
}

impl Default for BaConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            period: 1,
            window: 25,
            fixed: 7,
            max_iterations: 5,
            huber: 1.0,
        }
    }
}

/// Every tunable of the pipeline.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Seed of every random choice (RANSAC).
    pub seed: u64,
    /// Corner detection.
    pub features: FeatureConfig,
    /// KLT tracking.
    pub tracking: TrackingConfig,
    /// Bootstrap.
    pub bootstrap: BootstrapConfig,
    /// Localisation.
    pub localisation: LocalisationConfig,
    /// Mapping.
    pub mapping: MappingConfig,
    /// Keyframe selection.
    pub keyframes: KeyframeConfig,
    /// Windowed bundle adjustment.
    pub ba: BaConfig,
}

/// A config that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What the OS said.
        message: String,
    },
    /// Not valid TOML, or an unknown key, or a value of the wrong type.
    #[error("{source_name}:{line}: {message}")]
    Parse {
        /// The file (or "config").
        source_name: String,
        /// 1-based line.
        line: usize,
        /// The parser's message (it names the key).
        message: String,
    },
    /// A value out of range.
    #[error("config key `{key}`: {message}")]
    Invalid {
        /// The dotted key, e.g. `mapping.min_bearing_angle_deg`.
        key: &'static str,
        /// Why.
        message: String,
    },
}

fn positive(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key,
            message: format!("must be a positive number, got {v}"),
        })
    }
}

fn fraction(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key,
            message: format!("must be in [0, 1], got {v}"),
        })
    }
}

fn at_least(key: &'static str, v: usize, min: usize) -> Result<(), ConfigError> {
    if v >= min {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key,
            message: format!("must be at least {min}, got {v}"),
        })
    }
}

impl PipelineConfig {
    /// Parses TOML (every key optional; unknown keys are errors) and validates.
    pub fn from_toml_str(source_name: &str, text: &str) -> Result<Self, ConfigError> {
        let config: PipelineConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            source_name: source_name.to_string(),
            line: e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
                .unwrap_or(1),
            message: e.message().to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Reads and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&path.display().to_string(), &text)
    }

    /// The TOML text of this config.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let f = &self.features;
        at_least("features.rows", f.rows as usize, 1)?;
        at_least("features.cols", f.cols as usize, 1)?;
        at_least("features.per_cell", f.per_cell as usize, 1)?;
        positive("features.nms_radius", f.nms_radius as f64)?;
        fraction("features.min_quality", f.min_quality as f64)?;
        positive("features.min_distance", f.min_distance as f64)?;
        positive("features.kappa", f.kappa as f64)?;
        let t = &self.tracking;
        if t.window % 2 == 0 || !(3..=51).contains(&t.window) {
            return Err(ConfigError::Invalid {
                key: "tracking.window",
                message: format!("must be odd in 3..=51, got {}", t.window),
            });
        }
        at_least("tracking.levels", t.levels as usize, 1)?;
        at_least("tracking.max_iterations", t.max_iterations as usize, 1)?;
        positive("tracking.epsilon", t.epsilon as f64)?;
        positive(
            "tracking.max_forward_backward",
            t.max_forward_backward as f64,
        )?;
        let b = &self.bootstrap;
        positive("bootstrap.min_baseline_ratio", b.min_baseline_ratio)?;
        at_least("bootstrap.min_inliers", b.min_inliers, 8)?;
        positive("bootstrap.ransac_threshold", b.ransac_threshold)?;
        at_least("bootstrap.ransac_iterations", b.ransac_iterations, 1)?;
        positive("bootstrap.max_depth_factor", b.max_depth_factor)?;
        at_least("bootstrap.max_frames", b.max_frames, 1)?;
        let l = &self.localisation;
        positive("localisation.ransac_threshold", l.ransac_threshold)?;
        at_least("localisation.ransac_iterations", l.ransac_iterations, 1)?;
        at_least("localisation.min_inliers", l.min_inliers, 4)?;
        positive("localisation.huber", l.huber)?;
        let m = &self.mapping;
        positive("mapping.min_bearing_angle_deg", m.min_bearing_angle_deg)?;
        at_least("mapping.promote_age", m.promote_age, 1)?;
        positive("mapping.promote_pixels", m.promote_pixels)?;
        positive("mapping.max_reprojection", m.max_reprojection)?;
        positive("mapping.max_depth_factor", m.max_depth_factor)?;
        at_least("mapping.max_landmarks", m.max_landmarks, 10)?;
        positive("mapping.thinning_radius", m.thinning_radius as f64)?;
        at_least("mapping.max_candidates", m.max_candidates, 1)?;
        let a = &self.ba;
        let k = &self.keyframes;
        positive("keyframes.parallax_deg", k.parallax_deg)?;
        fraction("keyframes.min_tracked_fraction", k.min_tracked_fraction)?;
        at_least("keyframes.max_interval", k.max_interval, 1)?;
        at_least("ba.period", a.period, 1)?;
        at_least("ba.window", a.window, 2)?;
        if a.fixed >= a.window {
            return Err(ConfigError::Invalid {
                key: "ba.fixed",
                message: format!("must be below ba.window ({}), got {}", a.window, a.fixed),
            });
        }
        at_least("ba.max_iterations", a.max_iterations, 1)?;
        positive("ba.huber", a.huber)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = PipelineConfig::default();
        c.validate().unwrap();
        let back = PipelineConfig::from_toml_str("x", &c.to_toml_string()).unwrap();
        assert_eq!(back, c);
        // Every key is optional.
        assert_eq!(PipelineConfig::from_toml_str("x", "").unwrap(), c);
    }

    #[test]
    fn bad_keys_and_values_are_named() {
        let e = PipelineConfig::from_toml_str("a.toml", "[mapping]\nmin_bearing_angle = 2.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.toml:2") && e.contains("min_bearing_angle"),
            "{e}"
        );
        let e =
            PipelineConfig::from_toml_str("a.toml", "[localisation]\nransac_threshold = -1.0\n")
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("localisation.ransac_threshold") && e.contains("-1"),
            "{e}"
        );
        let e = PipelineConfig::from_toml_str("a.toml", "[ba]\nhuber = nan\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ba.huber"), "{e}");
        let e = PipelineConfig::from_toml_str("a.toml", "[tracking]\nwindow = 20\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("tracking.window"), "{e}");
        let e = PipelineConfig::from_toml_str("a.toml", "[features]\nrows = \"four\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.toml:2"), "{e}");
        assert!(PipelineConfig::load(Path::new("/nonexistent/monocle.toml")).is_err());
    }

    #[test]
    fn the_shipped_configs_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        for name in ["default", "parking", "kitti", "malaga"] {
            PipelineConfig::load(&dir.join(format!("{name}.toml")))
                .unwrap_or_else(|e| panic!("{e}"));
        }
        // default.toml spells out exactly the defaults.
        assert_eq!(
            PipelineConfig::load(&dir.join("default.toml")).unwrap(),
            PipelineConfig::default()
        );
    }
}
