//! Range checks of every key; each error names its dotted key.

use monocle_tracking::TrackError;

use super::{ConfigError, PipelineConfig};

/// Upper bound of every count that sizes a buffer (corners per cell, caps, grid cells): far
/// above any useful value, low enough that no config can make the pipeline allocate without
/// bound.
const MAX_COUNT: usize = 1_000_000;

fn invalid(key: &'static str, message: String) -> Result<(), ConfigError> {
    Err(ConfigError::Invalid { key, message })
}

fn positive(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        invalid(key, format!("must be a positive number, got {v}"))
    }
}

fn fraction(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        invalid(key, format!("must be in [0, 1], got {v}"))
    }
}

fn probability(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        invalid(key, format!("must be in (0, 1), got {v}"))
    }
}

fn count(key: &'static str, v: usize, min: usize) -> Result<(), ConfigError> {
    if v < min {
        invalid(key, format!("must be at least {min}, got {v}"))
    } else if v > MAX_COUNT {
        invalid(key, format!("must be at most {MAX_COUNT}, got {v}"))
    } else {
        Ok(())
    }
}

/// The tracking section, through the tracker's own rules.
fn tracking(config: &PipelineConfig) -> Result<(), ConfigError> {
    let t = &config.tracking;
    // Stricter than the tracker: a zero threshold would never stop early.
    positive("tracking.epsilon", t.epsilon as f64)?;
    positive("tracking.realign_max_shift", t.realign_max_shift as f64)?;
    positive("tracking.realign_epsilon", t.realign_epsilon as f64)?;
    fraction(
        "tracking.realign_min_correlation",
        t.realign_min_correlation as f64,
    )?;
    match t.klt().validate() {
        Ok(()) => Ok(()),
        Err(TrackError::InvalidParameter { parameter, message }) => {
            let key = match parameter {
                "window" => "tracking.window",
                "levels" => "tracking.levels",
                "backward_levels" => "tracking.backward_levels",
                "max_iterations" => "tracking.max_iterations",
                "epsilon" => "tracking.epsilon",
                "max_forward_backward" => "tracking.max_forward_backward",
                _ => "tracking",
            };
            invalid(key, message)
        }
        Err(e) => invalid("tracking", e.to_string()),
    }
}

/// Checks every value's range.
pub(super) fn validate(config: &PipelineConfig) -> Result<(), ConfigError> {
    let f = &config.features;
    count("features.rows", f.rows as usize, 1)?;
    count("features.cols", f.cols as usize, 1)?;
    count("features.per_cell", f.per_cell as usize, 1)?;
    positive("features.nms_radius", f.nms_radius as f64)?;
    fraction("features.min_quality", f.min_quality as f64)?;
    positive("features.min_distance", f.min_distance as f64)?;
    positive("features.kappa", f.kappa as f64)?;
    if !monocle_features::smooth::is_valid_sigma(f.smoothing) {
        let max_sigma = monocle_features::smooth::MAX_SIGMA;
        invalid(
            "features.smoothing",
            format!(
                "must be a σ in [0, {max_sigma}] pixels, got {}",
                f.smoothing
            ),
        )?;
    }
    count("features.clahe_tiles", f.clahe_tiles as usize, 1)?;
    positive("features.clahe_clip_limit", f.clahe_clip_limit as f64)?;
    if f.detection_level >= config.tracking.levels {
        invalid(
            "features.detection_level",
            format!(
                "must be below tracking.levels ({}), got {}",
                config.tracking.levels, f.detection_level
            ),
        )?;
    }
    tracking(config)?;
    let b = &config.bootstrap;
    positive("bootstrap.min_baseline_ratio", b.min_baseline_ratio)?;
    positive("bootstrap.baseline_ratio", b.baseline_ratio)?;
    fraction("bootstrap.patient_fraction", b.patient_fraction)?;
    fraction("bootstrap.min_parallax_fraction", b.min_parallax_fraction)?;
    count("bootstrap.min_inliers", b.min_inliers, 8)?;
    positive("bootstrap.ransac_threshold", b.ransac_threshold)?;
    count("bootstrap.ransac_iterations", b.ransac_iterations, 1)?;
    probability("bootstrap.ransac_confidence", b.ransac_confidence)?;
    count(
        "bootstrap.ransac_min_iterations",
        b.ransac_min_iterations,
        1,
    )?;
    positive("bootstrap.max_depth_over_median", b.max_depth_over_median)?;
    positive("bootstrap.max_reprojection", b.max_reprojection)?;
    positive("bootstrap.pnp_ransac_threshold", b.pnp_ransac_threshold)?;
    count(
        "bootstrap.pnp_ransac_iterations",
        b.pnp_ransac_iterations,
        1,
    )?;
    count("bootstrap.max_frames", b.max_frames, 1)?;
    count("bootstrap.backfill_frames", b.backfill_frames, 0)?;
    let l = &config.localisation;
    positive("localisation.ransac_threshold", l.ransac_threshold)?;
    count("localisation.ransac_iterations", l.ransac_iterations, 1)?;
    probability("localisation.ransac_confidence", l.ransac_confidence)?;
    count(
        "localisation.ransac_min_iterations",
        l.ransac_min_iterations,
        1,
    )?;
    count("localisation.min_inliers", l.min_inliers, 4)?;
    positive("localisation.huber", l.huber)?;
    count("localisation.refine_iterations", l.refine_iterations, 1)?;
    let m = &config.mapping;
    positive("mapping.min_bearing_angle_deg", m.min_bearing_angle_deg)?;
    count("mapping.promote_age", m.promote_age, 1)?;
    positive("mapping.promote_pixels", m.promote_pixels)?;
    positive("mapping.max_reprojection", m.max_reprojection)?;
    positive(
        "mapping.max_depth_over_map_median",
        m.max_depth_over_map_median,
    )?;
    count("mapping.max_landmarks", m.max_landmarks, 10)?;
    positive("mapping.thinning_radius", m.thinning_radius as f64)?;
    count("mapping.max_candidates", m.max_candidates, 1)?;
    let k = &config.keyframes;
    positive("keyframes.parallax_deg", k.parallax_deg)?;
    fraction("keyframes.min_tracked_fraction", k.min_tracked_fraction)?;
    count("keyframes.max_interval", k.max_interval, 1)?;
    let a = &config.ba;
    count("ba.period", a.period, 1)?;
    count("ba.window", a.window, 2)?;
    if a.fixed >= a.window {
        return invalid(
            "ba.fixed",
            format!("must be below ba.window ({}), got {}", a.window, a.fixed),
        );
    }
    count("ba.max_iterations", a.max_iterations, 1)?;
    positive("ba.huber", a.huber)?;
    positive("ba.outlier_threshold", a.outlier_threshold)?;
    positive(
        "ba.self_calibration_min_rotation_deg",
        a.self_calibration_min_rotation_deg,
    )?;
    positive(
        "ba.self_calibration_min_correction_px",
        a.self_calibration_min_correction_px,
    )?;
    let l = &config.loop_closure;
    count("loop_closure.min_frames_apart", l.min_frames_apart, 1)?;
    count("loop_closure.candidates", l.candidates, 1)?;
    if !(l.min_similarity_ratio.is_finite() && l.min_similarity_ratio >= 0.0) {
        invalid(
            "loop_closure.min_similarity_ratio",
            format!("must be a number ≥ 0, got {}", l.min_similarity_ratio),
        )?;
    }
    count("loop_closure.consistent", l.consistent, 1)?;
    if !(1..=256).contains(&l.max_hamming) {
        invalid(
            "loop_closure.max_hamming",
            format!("must be in 1..=256, got {}", l.max_hamming),
        )?;
    }
    count("loop_closure.min_inliers", l.min_inliers, 3)?;
    positive("loop_closure.max_angle_deg", l.max_angle_deg)?;
    count("loop_closure.optimise_every", l.optimise_every, 1)?;
    Ok(())
}

/// Grid cells smaller than this (pixels, on either side) hold no more than one or two corners
/// after non-maxima suppression: a finer grid only costs memory.
const MIN_CELL_SIDE: u32 = 6;

/// The checks that need the image size.
pub(super) fn validate_for_image(
    config: &PipelineConfig,
    width: u32,
    height: u32,
) -> Result<(), ConfigError> {
    let f = &config.features;
    let sides = [
        ("features.rows", f.rows, height / MIN_CELL_SIDE),
        ("features.cols", f.cols, width / MIN_CELL_SIDE),
        // CLAHE's grid is clahe_tiles on both sides: tiles of at least a cell's side too.
        (
            "features.clahe_tiles",
            f.clahe_tiles,
            width.min(height) / MIN_CELL_SIDE,
        ),
    ];
    for (key, cells, max) in sides {
        if cells > max {
            return invalid(
                key,
                format!(
                    "must be at most {max} for {width}x{height} images (cells of at least \
                     {MIN_CELL_SIDE} pixels), got {cells}"
                ),
            );
        }
    }
    Ok(())
}
