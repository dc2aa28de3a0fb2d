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
