//! The configuration's own checks: defaults that validate and round-trip, out-of-range values
//! and unknown keys refused by name, and the shipped configs that load.

use std::path::Path;

use monocle_pipeline::PipelineConfig;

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
    let mut low = b.clone();
    low.baseline_ratio = 0.01;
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
    let e = PipelineConfig::from_toml_str("a.toml", "[localisation]\nransac_threshold = -1.0\n")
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
        PipelineConfig::load(&dir.join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
    }
    // default.toml spells out exactly the defaults.
    assert_eq!(
        PipelineConfig::load(&dir.join("default.toml")).unwrap(),
        PipelineConfig::default()
    );
}
