//! Every parser of the io crate takes arbitrary bytes and arbitrary numbers without panicking
//! or allocating beyond what its input holds: it gives a value or an error naming the file.
//! (A parser that trusted a count from its input and allocated for it would abort the test.)

use std::path::Path;

use monocle_camera::{Camera, Intrinsics};
use monocle_io::calibration::parse_calibration;
use monocle_io::calibration::parse_camera_txt;
use monocle_io::calibration::{parse_camera_toml, parse_k_txt, parse_kitti_calib};
use monocle_io::ply::parse_ply;
use monocle_io::timestamp::parse_times;
use monocle_io::trajectory::{parse_euroc, parse_kitti, parse_tum};
use monocle_io::Timestamp;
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

fn every_text_parser(text: &str) {
    let p = Path::new("input.txt");
    let _ = parse_k_txt(p, text);
    let _ = parse_kitti_calib(p, text);
    let _ = parse_kitti(p, text);
    let _ = parse_tum(p, text);
    let _ = parse_euroc(p, text);
    let _ = parse_times(p, text);
    let _ = parse_ply(p, text.as_bytes());
    let _ = Timestamp::parse(text);
    for name in ["a.yaml", "a.xml", "camera.toml", "K.txt"] {
        if let Ok(c) = parse_calibration(Path::new(name), text) {
            let (w, h) = c.resolution.unwrap_or((320, 240));
            let _ = c.camera(w, h, None);
        }
    }
    if let Ok(c) = parse_camera_txt(p, text) {
        let _ = Camera::new(c.size.0, c.size.1, c.intrinsics, c.distortion);
    }
    // A camera.toml that parses must still give a camera or an error, never a panic.
    if let Ok(d) = parse_camera_toml(p, text) {
        let k = Intrinsics::new(300.0, 300.0, 160.0, 120.0).unwrap();
        let _ = Camera::new(320, 240, k, d);
    }
    // Errors name the file.
    if let Err(e) = parse_tum(p, text) {
        assert!(e.to_string().contains("input.txt"), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..4096)) {
        let _ = parse_ply(Path::new("x.ply"), &bytes);
        every_text_parser(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn arbitrary_numbers(text in number_soup()) {
        every_text_parser(&text);
    }

    #[test]
    fn arbitrary_ply_headers(
        format in prop::sample::select(vec!["ascii", "binary_little_endian", "binary_big_endian"]),
        count in prop_oneof![0u64..5, Just(u64::MAX), Just(1u64 << 40)],
        props in prop::collection::vec(prop::sample::select(vec!["float x", "float y", "float z", "double x", "uchar red", "char q", "list uchar int i", "bogus t"]), 0..6),
        body in prop::collection::vec(any::<u8>(), 0..256),
    ) {
        let mut bytes = format!("ply\nformat {format} 1.0\nelement vertex {count}\n").into_bytes();
        for p in props {
            bytes.extend_from_slice(format!("property {p}\n").as_bytes());
        }
        bytes.extend_from_slice(b"end_header\n");
        bytes.extend_from_slice(&body);
        let _ = parse_ply(Path::new("x.ply"), &bytes);
    }

    /// The calibration formats' own structure with arbitrary numbers and model names.
    #[test]
    fn arbitrary_calibrations(
        t in prop::collection::vec(token(), 0..24),
        model in prop::sample::select(vec!["plumb_bob", "radtan", "equidistant", "fisheye", "fov", "rational_polynomial", "omni", "none", "FOV", "RadTan", "EquiDistant", "Pinhole"]),
        rows in 0usize..6, cols in 0usize..6,
    ) {
        let list = |a: usize, b: usize| t.get(a.min(t.len())..b.min(t.len())).unwrap_or_default().join(", ");
        let opencv = format!(
            "%YAML:1.0\n---\nimage_width: {}\nimage_height: {}\ndistortion_model: {model}\ncamera_matrix: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {} ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {cols}\n   dt: d\n   data: [ {} ]\n",
            list(0, 1), list(1, 2), list(2, 11), list(11, 24));
        let kalibr = format!(
            "cam0:\n  camera_model: pinhole\n  distortion_model: {model}\n  distortion_coeffs: [{}]\n  intrinsics: [{}]\n  resolution: [{}]\n",
            list(0, 5), list(5, 9), list(9, 11));
        let xml = format!(
            "<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>{}</image_width><image_height>{}</image_height>\n<distortion_model>{model}</distortion_model>\n<camera_matrix type_id=\"opencv-matrix\"><rows>{rows}</rows><cols>{cols}</cols><dt>d</dt><data>{}</data></camera_matrix>\n<distortion_coefficients type_id=\"opencv-matrix\"><rows>1</rows><cols>{cols}</cols><dt>d</dt><data>{}</data></distortion_coefficients>\n</opencv_storage>\n",
            list(0, 1), list(1, 2), list(2, 11).replace(',', " "), list(11, 24).replace(',', " "));
        let camera_txt = format!("{model} {}\n{}\n{}\n{}\n", list(0, 8).replace(',', " "), list(8, 10).replace(',', " "), list(10, 15).replace(',', " "), list(15, 17).replace(',', " "));
        for (name, text) in [("a.yaml", &opencv), ("camchain.yaml", &kalibr), ("a.xml", &xml)] {
            match parse_calibration(Path::new(name), text) {
                Ok(c) => {
                    let (w, h) = c.resolution.unwrap_or((320, 240));
                    let _ = c.camera(w, h, None);
                }
                Err(e) => prop_assert!(e.to_string().contains(name), "{}", e),
            }
        }
        if let Ok(c) = parse_camera_txt(Path::new("camera.txt"), &camera_txt) {
            let _ = Camera::new(c.size.0, c.size.1, c.intrinsics, c.distortion);
        }
    }

    #[test]
    fn arbitrary_camera_toml_numbers(
        model in prop::sample::select(vec!["none", "radial-tangential", "kannala-brandt", "vamr-radial"]),
        values in prop::collection::vec(prop_oneof![any::<f64>(), -2.0..2.0f64, -1e-5..1e-5f64], 6),
        w in 1u32..2000, h in 1u32..2000,
        k in prop::array::uniform4(prop_oneof![any::<f64>(), 1.0..2000.0f64]),
    ) {
        let keys = ["k1", "k2", "k3", "k4", "p1", "p2"];
        let mut text = format!("[distortion]\nmodel = \"{model}\"\n");
        for (key, v) in keys.iter().zip(&values) {
            if v.is_finite() {
                text += &format!("{key} = {v:e}\n");
            }
        }
        if let Ok(d) = parse_camera_toml(Path::new("camera.toml"), &text) {
            if let Ok(intrinsics) = Intrinsics::new(k[0], k[1], k[2], k[3]) {
                let _ = Camera::new(w, h, intrinsics, d);
            }
        }
    }
}
