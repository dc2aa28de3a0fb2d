//! A config file as the CLI reads it: the pipeline's sections, and the `[odometry]` section
//! that belongs to the fusion.

use std::path::Path;

use monocle_fusion::FusionConfig;
use monocle_pipeline::PipelineConfig;

pub fn load_config(
    path: Option<&Path>,
    seed: Option<u64>,
) -> Result<PipelineConfig, Box<dyn std::error::Error>> {
    Ok(load_configs(path, seed)?.0)
}

/// The pipeline's config and the `[odometry]` section of the same file (the fusion's, which
/// the pipeline does not know). The section's lines are blanked before the pipeline parses
/// the rest, so that its error messages keep their line numbers.
pub fn load_configs(
    path: Option<&Path>,
    seed: Option<u64>,
) -> Result<(PipelineConfig, FusionConfig), Box<dyn std::error::Error>> {
    let (mut config, fusion) = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let (rest, section) = split_odometry_section(&text);
            let name = p.display().to_string();
            let fusion: FusionConfig = toml::from_str::<OdometrySection>(&section)
                .map_err(|e| format!("{name} [odometry]: {}", e.message()))?
                .odometry;
            fusion.validate().map_err(|e| format!("{name}: {e}"))?;
            (PipelineConfig::from_toml_str(&name, &rest)?, fusion)
        }
        None => (PipelineConfig::default(), FusionConfig::default()),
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
