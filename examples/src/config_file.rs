//! A config file as the CLI reads it: the pipeline's sections, and the `[odometry]` section
//! that belongs to the fusion.

use std::path::Path;

use monocle_fusion::FusionConfig;
use monocle_pipeline::PipelineConfig;

/// The configs carried by the binary, chosen with `--preset NAME`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// `configs/default.toml`: the defaults.
    Default,
    /// `configs/fast.toml`: fewer, cheaper tracks and keyframes (corners from the half-size
    /// level, a 15 px KLT window), for a median frame a fifth to two fifths of the default's
    /// at some accuracy (README.md's results table has both).
    Fast,
}

impl Preset {
    /// The preset `--preset NAME` names (`default`, `fast`), if any.
    pub fn named(name: &str) -> Option<Self> {
        <Self as clap::ValueEnum>::from_str(name, false).ok()
    }

    /// How errors name it, and its text.
    fn source(self) -> (&'static str, &'static str) {
        match self {
            Preset::Default => (
                "preset default (configs/default.toml)",
                include_str!("../../configs/default.toml"),
            ),
            Preset::Fast => (
                "preset fast (configs/fast.toml)",
                include_str!("../../configs/fast.toml"),
            ),
        }
    }
}

/// Where a command's config comes from: a file (`--config`), a preset (`--preset`), or
/// neither (the defaults).
#[derive(Debug, Clone, Copy, Default)]
pub enum ConfigSource<'a> {
    /// The defaults.
    #[default]
    Defaults,
    /// A TOML file.
    File(&'a Path),
    /// A config the binary carries.
    Preset(Preset),
}

impl<'a> ConfigSource<'a> {
    /// `--config` if given, else `--preset` if given (clap refuses both), else the defaults.
    pub fn of(file: Option<&'a Path>, preset: Option<Preset>) -> Self {
        match (file, preset) {
            (Some(f), _) => ConfigSource::File(f),
            (None, Some(p)) => ConfigSource::Preset(p),
            (None, None) => ConfigSource::Defaults,
        }
    }
}

pub fn load_config(
    source: ConfigSource<'_>,
    seed: Option<u64>,
) -> Result<PipelineConfig, Box<dyn std::error::Error>> {
    Ok(load_configs(source, seed)?.0)
}

/// The pipeline's config and the `[odometry]` section of the same file (the fusion's, which
/// the pipeline does not know). The section's lines are blanked before the pipeline parses
/// the rest, so that its error messages keep their line numbers.
pub fn load_configs(
    source: ConfigSource<'_>,
    seed: Option<u64>,
) -> Result<(PipelineConfig, FusionConfig), Box<dyn std::error::Error>> {
    let parse = |name: &str, text: &str| -> Result<_, Box<dyn std::error::Error>> {
        let (rest, section) = split_odometry_section(text);
        let fusion: FusionConfig = toml::from_str::<OdometrySection>(&section)
            .map_err(|e| format!("{name} [odometry]: {}", e.message()))?
            .odometry;
        fusion.validate().map_err(|e| format!("{name}: {e}"))?;
        Ok((PipelineConfig::from_toml_str(name, &rest)?, fusion))
    };
    let (mut config, fusion) = match source {
        ConfigSource::File(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            parse(&p.display().to_string(), &text)?
        }
        ConfigSource::Preset(preset) => {
            let (name, text) = preset.source();
            parse(name, text)?
        }
        ConfigSource::Defaults => (PipelineConfig::default(), FusionConfig::default()),
    };
    if let Some(s) = seed {
        config.seed = s;
    }
    Ok((config, fusion))
}

#[derive(serde::Deserialize)]
struct OdometrySection {
    #[serde(default)]
    odometry: FusionConfig,
}

/// The text without the `[odometry]` table (its lines blanked), and that table's text.
fn split_odometry_section(text: &str) -> (String, String) {
    let (mut rest, mut section) = (String::new(), String::new());
    let mut inside = false;
    for line in text.lines() {
        let header = line.trim_start();
        if header.starts_with('[') {
            inside = header.trim_end().trim_end_matches(|c: char| c != ']') == "[odometry]";
        }
        if inside {
            section += line;
        } else {
            rest += line;
        }
        rest.push('\n');
        section.push('\n');
    }
    (rest, section)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_loads_and_fast_differs_from_the_defaults() {
        let default = load_config(ConfigSource::Preset(Preset::Default), None).unwrap();
        assert_eq!(default, PipelineConfig::default());
        let fast = load_config(ConfigSource::Preset(Preset::Fast), None).unwrap();
        assert_ne!(fast, default);
        assert_eq!(fast.seed, default.seed);
        let seeded = load_config(ConfigSource::Preset(Preset::Fast), Some(7)).unwrap();
        assert_eq!(seeded.seed, 7);
    }
}
