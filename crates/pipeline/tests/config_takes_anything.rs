//! Every config key takes arbitrary values: parsing gives a config or an error naming the key,
//! and a config that passes validation for an image size runs on frames of that size without
//! panicking (a pyramid level smaller than the KLT window once crashed the tracker).

use std::sync::OnceLock;

use image::GrayImage;
use monocle_camera::Camera;
use monocle_datasets::Dataset;
use monocle_pipeline::{PipelineConfig, VisualOdometry};
use monocle_sim::{Motion, SimConfig, SimSequence};
use proptest::prelude::*;

/// Every `(section, key)` of the default config, with its default value.
fn keys() -> &'static Vec<(String, String, toml::Value)> {
    static KEYS: OnceLock<Vec<(String, String, toml::Value)>> = OnceLock::new();
    KEYS.get_or_init(|| {
        let table: toml::Table =
            toml::from_str(&PipelineConfig::default().to_toml_string()).unwrap();
        let mut out = Vec::new();
        for (section, v) in table {
            match v {
                toml::Value::Table(t) => {
                    for (k, v) in t {
                        out.push((section.clone(), k, v));
                    }
                }
                other => out.push((String::new(), section, other)),
            }
        }
        out
    })
}

/// A few frames of a small rendered sequence, and its camera.
fn frames() -> &'static (Camera, Vec<GrayImage>) {
    static FRAMES: OnceLock<(Camera, Vec<GrayImage>)> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let seq = SimSequence::new(&SimConfig {
            motion: Motion::Forward,
            frames: 4,
            width: 96,
            height: 72,
            ..SimConfig::default()
        })
        .unwrap();
        let images = (0..4).map(|i| seq.frame(i).unwrap().image).collect();
        (seq.camera().clone(), images)
    })
}

/// A value of the same TOML type as `default`, often far outside its range.
fn value_like(default: &toml::Value) -> BoxedStrategy<toml::Value> {
    match default {
        toml::Value::Integer(d) => {
            let d = *d;
            prop_oneof![
                Just(d),
                -3i64..64,
                any::<i64>(),
                prop::sample::select(vec![0, 1, 2, 100_000, 1 << 32, i64::MAX]),
                (0i64..8).prop_map(move |k| d.saturating_mul(k)),
            ]
            .prop_map(toml::Value::Integer)
            .boxed()
        }
        toml::Value::Float(d) => {
            let d = *d;
            prop_oneof![
                Just(d),
                any::<f64>(),
                -2.0..2.0f64,
                prop::sample::select(vec![0.0, -0.0, 1e-300, 1e300, f64::NAN, f64::INFINITY]),
                (0.0..10.0f64).prop_map(move |k| d * k),
            ]
            .prop_map(toml::Value::Float)
            .boxed()
        }
        toml::Value::Boolean(_) => any::<bool>().prop_map(toml::Value::Boolean).boxed(),
        other => Just(other.clone()).boxed(),
    }
}

/// A config text with a few keys set to arbitrary values of their type.
fn config_text() -> impl Strategy<Value = String> {
    prop::collection::vec(0..keys().len(), 1..6)
        .prop_flat_map(|picked| {
            let values: Vec<_> = picked.iter().map(|&i| value_like(&keys()[i].2)).collect();
            (Just(picked), values)
        })
        .prop_map(|(picked, values)| {
            let mut table = toml::Table::new();
            for (i, v) in picked.into_iter().zip(values) {
                let (section, key, _) = &keys()[i];
                if section.is_empty() {
                    table.insert(key.clone(), v);
                } else {
                    table
                        .entry(section.clone())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                        .as_table_mut()
                        .unwrap()
                        .insert(key.clone(), v);
                }
            }
            toml::to_string(&table).unwrap()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_is_a_config_or_an_error(bytes in prop::collection::vec(any::<u8>(), 0..1024)) {
        let _ = PipelineConfig::from_toml_str("c.toml", &String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn a_config_that_validates_runs(text in config_text()) {
        let Ok(config) = PipelineConfig::from_toml_str("c.toml", &text) else {
            return Ok(());
        };
        let (camera, images) = frames();
        if config.validate_for_image(camera.width(), camera.height()).is_err() {
            return Ok(());
        }
        let mut vo = match VisualOdometry::new(camera.clone(), config) {
            Ok(vo) => vo,
            Err(_) => return Ok(()),
        };
        for image in images {
            let _ = vo.process(image);
        }
    }
}
