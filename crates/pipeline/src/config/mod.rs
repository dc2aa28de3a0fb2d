//! Every tunable of the pipeline in one TOML-backed struct, a section per stage
//! ([`sections`]). Unknown keys and out-of-range values are errors that name the key.

use std::path::Path;

use serde::{Deserialize, Serialize};

mod loop_closure;
mod sections;
mod validate;

pub use loop_closure::LoopClosureConfig;
pub use sections::{
    BaConfig, BaSchedule, BootstrapConfig, Equalize, FeatureConfig, KeyframeConfig,
    LocalisationConfig, MappingConfig, Realign, TrackingConfig,
};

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
    /// Place recognition and loop closure.
    pub loop_closure: LoopClosureConfig,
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

    /// Checks every value's range (see `validate.rs`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate::validate(self)
    }

    /// [`Self::validate`], and the checks that depend on the image size (the detection
    /// grid's cells must be at least 8 pixels on a side). Pyramid levels smaller than the
    /// KLT window are not an error: the tracker leaves them out.
    pub fn validate_for_image(&self, width: u32, height: u32) -> Result<(), ConfigError> {
        validate::validate(self)?;
        validate::validate_for_image(self, width, height)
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
    fn grids_finer_than_the_image_allows_are_refused() {
        let mut c = PipelineConfig::default();
        c.validate_for_image(64, 64).unwrap();
        c.features.rows = 100_000;
        c.features.cols = 100_000;
        // Within the general bound, refused for the image.
        assert!(c.validate().is_ok());
        let e = c.validate_for_image(640, 480).unwrap_err().to_string();
        assert!(
            e.contains("features.rows") && e.contains("at most 80"),
            "{e}"
        );
        c.features.rows = 80;
        let e = c.validate_for_image(640, 480).unwrap_err().to_string();
        assert!(
            e.contains("features.cols") && e.contains("at most 106"),
            "{e}"
        );
        c.features.cols = 106;
        c.validate_for_image(640, 480).unwrap();
        // CLAHE's grid too: a huge one once asked for 2.5 TB of tile tables.
        c.features.clahe_tiles = 100_000;
        let e = c.validate_for_image(640, 480).unwrap_err().to_string();
        assert!(
            e.contains("features.clahe_tiles") && e.contains("at most 80"),
            "{e}"
        );
    }

    #[test]
    fn a_smoothing_that_is_not_a_sigma_is_refused() {
        for sigma in [f32::NAN, -0.5, 10.5, f32::INFINITY] {
            let mut c = PipelineConfig::default();
            c.features.smoothing = sigma;
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains("features.smoothing"), "{sigma}: {e}");
        }
        let mut c = PipelineConfig::default();
        c.features.smoothing = 0.0;
        c.validate().unwrap();
    }

    #[test]
    fn the_bootstrap_waits_for_the_wide_baseline_only_while_its_corners_last() {
        let b = PipelineConfig::default().bootstrap;
        assert_eq!(b.required_baseline_ratio(0.9), 0.1);
        assert_eq!(b.required_baseline_ratio(0.5), 0.05);
        // A patient ratio below the floor never lowers it.
        let low = BootstrapConfig {
            baseline_ratio: 0.01,
            ..b.clone()
        };
        assert_eq!(low.required_baseline_ratio(0.9), 0.05);
        for (key, value) in [
            ("baseline_ratio", f64::NAN),
            ("baseline_ratio", 0.0),
            ("patient_fraction", 1.5),
            ("patient_fraction", f64::NAN),
        ] {
            let mut c = PipelineConfig::default();
            match key {
                "baseline_ratio" => c.bootstrap.baseline_ratio = value,
                _ => c.bootstrap.patient_fraction = value,
            }
            let e = c.validate().unwrap_err().to_string();
            assert!(
                e.contains(&format!("bootstrap.{key}")),
                "{key} {value}: {e}"
            );
        }
    }

    #[test]
    fn counts_that_size_the_tracker_are_bounded() {
        for (text, key) in [
            ("[tracking]\nlevels = 4000000000\n", "tracking.levels"),
            ("[tracking]\nlevels = 100000000\n", "tracking.levels"),
            ("[tracking]\nlevels = 17\n", "tracking.levels"),
            (
                "[tracking]\nbackward_levels = 99\n",
                "tracking.backward_levels",
            ),
            (
                "[tracking]\nmax_iterations = 100000000\n",
                "tracking.max_iterations",
            ),
        ] {
            let e = PipelineConfig::from_toml_str("a.toml", text)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(key) && (e.contains("at most") || e.contains("1..=")),
                "{e}"
            );
        }
        PipelineConfig::from_toml_str("a.toml", "[tracking]\nlevels = 16\n").unwrap();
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
        let e = PipelineConfig::from_toml_str("a.toml", "[features]\ndetection_level = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("features.detection_level"), "{e}");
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
        for name in ["default", "fast", "parking", "kitti", "malaga"] {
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
