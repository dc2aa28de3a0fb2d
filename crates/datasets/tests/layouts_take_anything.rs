//! The dataset files read through `open_dataset` take arbitrary content without panicking.

use monocle_io::image_io::write_png;
use proptest::prelude::*;

/// Tokens that break naive parsers: huge, tiny, signed zero, non-finite, hex, separators,
/// counts that would allocate terabytes, and the keywords of the formats.
fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| format!("{v}{v}")),
        (-400i32..400).prop_map(|e| format!("1e{e}")),
        prop::sample::select(vec![
            "nan",
            "NaN",
            "inf",
            "-inf",
            "-0",
            "0x10",
            "1e309",
            ",",
            ",,",
            "P0:",
            "#",
            "",
            "ply",
            "format",
            "ascii",
            "1.0",
            "binary_little_endian",
            "element",
            "vertex",
            "property",
            "float",
            "double",
            "uchar",
            "list",
            "end_header",
            "x",
            "y",
            "z",
            "red",
            "1000000000000",
            "18446744073709551616",
            "\u{feff}",
            "[distortion]",
            "model",
            "=",
            "\"none\"",
            "\"radial-tangential\"",
            "\"kannala-brandt\"",
            "\"vamr-radial\"",
            "k1",
            "k2",
            "k3",
            "k4",
            "p1",
            "p2",
            "1.403636579763555584e18",
        ])
        .prop_map(str::to_string),
    ]
}

/// Lines of such tokens, separated by spaces or commas.
fn number_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (prop::collection::vec(token(), 0..16), prop::bool::ANY),
        0..24,
    )
    .prop_map(|lines| {
        lines
            .into_iter()
            .map(|(t, comma)| t.join(if comma { "," } else { " " }))
            .collect::<Vec<_>>()
            .join("\n")
    })
}

/// The dataset files read through `open_dataset` (EuRoC's sensor.yaml and data.csv, TUM's
/// rgb.txt and groundtruth.txt): arbitrary content gives a dataset or an error, never a panic.
mod layouts {
    use super::*;

    fn soup_or_yaml() -> impl Strategy<Value = String> {
        prop_oneof![
            number_soup(),
            (prop::collection::vec(token(), 0..40)).prop_map(|t| {
                format!(
                    "%YAML:1.0\nT_BS:\n  data: [{}]\nresolution: [{}]\nintrinsics: [{}]\ndistortion_model: {}\ndistortion_coefficients: [{}]\n",
                    t.get(..16.min(t.len())).unwrap_or_default().join(", "),
                    t.get(16..18.min(t.len())).unwrap_or_default().join(", "),
                    t.get(18..22.min(t.len())).unwrap_or_default().join(", "),
                    t.get(22).map(String::as_str).unwrap_or("radial-tangential"),
                    t.get(23..).unwrap_or_default().join(", "),
                )
            }),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn euroc_and_tum_files(sensor in soup_or_yaml(), csv in number_soup(), gt in number_soup()) {
            let dir = tempfile::tempdir().unwrap();
            let cam = dir.path().join("mav0/cam0");
            std::fs::create_dir_all(cam.join("data")).unwrap();
            write_png(&cam.join("data/1.png"), &image::GrayImage::new(8, 6)).unwrap();
            std::fs::write(cam.join("sensor.yaml"), &sensor).unwrap();
            std::fs::write(cam.join("data.csv"), format!("1,1.png\n{csv}")).unwrap();
            std::fs::create_dir_all(dir.path().join("mav0/state_groundtruth_estimate0")).unwrap();
            std::fs::write(dir.path().join("mav0/state_groundtruth_estimate0/data.csv"), &gt).unwrap();
            let _ = monocle_datasets::open_dataset(dir.path());

            let tum = dir.path().join("rgbd_dataset_freiburg3_x");
            std::fs::create_dir_all(tum.join("rgb")).unwrap();
            write_png(&tum.join("rgb/1.png"), &image::GrayImage::new(640, 480)).unwrap();
            std::fs::write(tum.join("rgb.txt"), format!("1 rgb/1.png\n{csv}")).unwrap();
            std::fs::write(tum.join("groundtruth.txt"), &gt).unwrap();
            let _ = monocle_datasets::open_dataset(&tum);
        }
    }
}
