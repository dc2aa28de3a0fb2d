//! TUM mono VO's `camera.txt`, as DSO reads it:
//!
//! ```text
//! 0.535719308086809 0.669566858850269 0.493248545285398 0.500408664348414 0.897966326944875
//! 1280 1024
//! crop
//! 640 480
//! ```
//!
//! Line 1 is the lens: `fx fy cx cy ω` of the FOV model (legacy, no name), or a model name
//! first: `FOV`, `Pinhole fx fy cx cy 0`, `RadTan fx fy cx cy k1 k2 p1 p2`, `EquiDistant` /
//! `KannalaBrandt fx fy cx cy k1 k2 k3 k4`. When cx and cy are both below 1 the numbers are
//! relative to the image size, and, as DSO does, `fx·w, fy·h, cx·w − 0.5, cy·h − 0.5` are the
//! pixel intrinsics (the half pixel moves the origin from a pixel's corner to its centre).
//! Line 2 is the input size, checked against the frames. Lines 3 and 4 are the rectification
//! DSO would apply (`crop`, `full`, `none` or output intrinsics) and its output size: monocle
//! tracks on the original pixels through the lens model, so they are read, checked and shown,
//! but not used.

use std::path::Path;

use monocle_camera::{Distortion, Intrinsics};

use super::named::{named_distortion, resolution};
use crate::text::parse_numbers;
use crate::IoError;

/// What a TUM mono `camera.txt` says.
#[derive(Debug, Clone, PartialEq)]
pub struct TumMonoCamera {
    /// The model's name as written (`FOV` for the legacy line without one).
    pub model: String,
    /// Pixel intrinsics (converted from relative units when the file uses them).
    pub intrinsics: Intrinsics,
    /// The lens.
    pub distortion: Distortion,
    /// Whether line 1 was in relative units.
    pub relative: bool,
    /// Line 2: the input size.
    pub size: (u32, u32),
    /// Lines 3 and 4, as written (the rectification DSO would do), when present.
    pub rectification: Option<String>,
}

/// Parses a TUM mono / DSO `camera.txt` (see the module's documentation).
pub fn parse_camera_txt(path: &Path, text: &str) -> Result<TumMonoCamera, IoError> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let Some(&(n1, first)) = lines.first() else {
        return Err(IoError::layout(path, "empty file"));
    };
    let (name, rest) = match first.split_once(char::is_whitespace) {
        Some((w, rest)) if w.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) => {
            (Some(w), rest)
        }
        _ => (None, first),
    };
    let p = parse_numbers(path, n1, rest)?;
    let model = name.unwrap_or("FOV").to_string();
    let expected = match model.as_str() {
        "FOV" | "Pinhole" => 5,
        "RadTan" | "EquiDistant" | "KannalaBrandt" => 8,
        other => {
            return Err(IoError::parse(
                path,
                n1,
                format!("camera model `{other}` is not supported (FOV, Pinhole, RadTan, EquiDistant, KannalaBrandt)"),
            ))
        }
    };
    if p.len() != expected {
        return Err(IoError::parse(
            path,
            n1,
            format!(
                "{model} needs {expected} numbers (fx fy cx cy and its parameters), found {}",
                p.len()
            ),
        ));
    }
    let Some(&(n2, size_line)) = lines.get(1) else {
        return Err(IoError::layout(
            path,
            "line 2 (the image size, `width height`) is missing",
        ));
    };
    let size = match parse_numbers(path, n2, size_line)?.as_slice() {
        [w, h] => resolution(path, *w, *h)?,
        _ => return Err(IoError::parse(path, n2, "expected `width height`")),
    };
    let relative = p[2] < 1.0 && p[3] < 1.0;
    let (w, h) = (f64::from(size.0), f64::from(size.1));
    let (fx, fy, cx, cy) = if relative {
        (p[0] * w, p[1] * h, p[2] * w - 0.5, p[3] * h - 0.5)
    } else {
        (p[0], p[1], p[2], p[3])
    };
    let intrinsics =
        Intrinsics::new(fx, fy, cx, cy).map_err(|e| IoError::parse(path, n1, e.to_string()))?;
    let distortion = match model.as_str() {
        "FOV" if p[4] != 0.0 => Distortion::Fov { omega: p[4] },
        "FOV" => Distortion::None,
        "Pinhole" if p[4] != 0.0 => {
            return Err(IoError::parse(
                path,
                n1,
                "Pinhole takes a fifth number of 0",
            ))
        }
        "Pinhole" => Distortion::None,
        "RadTan" => named_distortion("radtan", &p[4..]).map_err(|m| IoError::parse(path, n1, m))?,
        _ => named_distortion("equidistant", &p[4..]).map_err(|m| IoError::parse(path, n1, m))?,
    };
    let rectification = match (lines.get(2), lines.get(3)) {
        (None, _) => None,
        (Some(&(n3, mode)), out) => {
            let named = ["crop", "full", "none"].contains(&mode);
            if !named {
                let v = parse_numbers(path, n3, mode).unwrap_or_default();
                if v.len() != 5 {
                    return Err(IoError::parse(
                        path,
                        n3,
                        "expected `crop`, `full`, `none` or the output intrinsics `fx fy cx cy 0`",
                    ));
                }
            }
            let out = match out {
                Some(&(n4, out)) => {
                    match parse_numbers(path, n4, out)?.as_slice() {
                        [w, h] => resolution(path, *w, *h)?,
                        _ => {
                            return Err(IoError::parse(
                                path,
                                n4,
                                "expected the output size `width height`",
                            ))
                        }
                    };
                    format!(", output {out}")
                }
                None => String::new(),
            };
            Some(format!("{mode}{out}"))
        }
    };
    if let Some(&(n, _)) = lines.get(4) {
        return Err(IoError::parse(
            path,
            n,
            "camera.txt has 4 lines; this is a fifth",
        ));
    }
    Ok(TumMonoCamera {
        model,
        intrinsics,
        distortion,
        relative,
        size,
        rectification,
    })
}

#[cfg(test)]
mod tests {
    use monocle_camera::Camera;

    use super::*;

    #[test]
    fn the_dsos_relative_fov_line_becomes_pixel_intrinsics() {
        // The first line of TUM mono's sequence 01, relative units.
        let text = "0.349153000000000 0.436593000000000 0.493140000000000 0.499021000000000 0.933271000000000\n1280 1024\ncrop\n640 480\n";
        let c = parse_camera_txt(Path::new("camera.txt"), text).unwrap();
        assert!(c.relative);
        assert_eq!(c.model, "FOV");
        assert_eq!(c.size, (1280, 1024));
        assert_eq!(c.rectification.as_deref(), Some("crop, output 640 480"));
        let k = c.intrinsics;
        assert!((k.fx - 0.349153 * 1280.0).abs() < 1e-9);
        assert!((k.fy - 0.436593 * 1024.0).abs() < 1e-9);
        assert!((k.cx - (0.49314 * 1280.0 - 0.5)).abs() < 1e-9);
        assert!((k.cy - (0.499021 * 1024.0 - 0.5)).abs() < 1e-9);
        assert_eq!(c.distortion, Distortion::Fov { omega: 0.933271 });
        // Named models in absolute units; a zero ω is a pinhole.
        let p = Path::new("camera.txt");
        let named = parse_camera_txt(p, "FOV 400 400 320 240 0\n640 480\n").unwrap();
        assert_eq!(named.distortion, Distortion::None);
        assert!(!named.relative);
        let rt = parse_camera_txt(
            p,
            "RadTan 400 400 320 240 -0.28 0.07 0.0002 0.00002\n640 480\n",
        )
        .unwrap();
        assert!(matches!(rt.distortion, Distortion::RadialTangential { k3, .. } if k3 == 0.0));
        let kb = parse_camera_txt(
            p,
            "EquiDistant 190 190 254 256 0.003 0.0007 -0.002 0.0002\n512 512\n",
        )
        .unwrap();
        assert!(matches!(kb.distortion, Distortion::KannalaBrandt { .. }));
    }

    #[test]
    fn bad_camera_txt_names_the_line() {
        let p = Path::new("camera.txt");
        for (text, line, needle) in [
            ("", 0, "empty"),
            ("Omni 1 2 3 4 5\n640 480\n", 1, "Omni"),
            ("FOV 400 400 320 240\n640 480\n", 1, "5 numbers"),
            ("400 400 320 240 0.9\n", 0, "line 2"),
            ("400 400 320 240 0.9\n640\n", 2, "width height"),
            ("400 400 320 240 0.9\n640 480\nsideways\n", 3, "crop"),
            (
                "400 400 320 240 0.9\n640 480\ncrop\n640\n",
                4,
                "output size",
            ),
            (
                "400 400 320 240 0.9\n640 480\ncrop\n640 480\nmore\n",
                5,
                "fifth",
            ),
            ("Pinhole 400 400 320 240 0.5\n640 480\n", 1, "0"),
            ("400 400 320 240 NaN\n640 480\n", 1, "NaN"),
            ("400 400 320 240 4.0\n640 480\n", 0, "omega"),
        ] {
            let e = parse_camera_txt(p, text)
                .map(|_| ())
                .and_then(|()| {
                    // Valid lines whose model the camera then refuses.
                    let c = parse_camera_txt(p, text)?;
                    Camera::new(c.size.0, c.size.1, c.intrinsics, c.distortion)?;
                    Ok(())
                })
                .expect_err(text)
                .to_string();
            if line > 0 {
                assert!(e.contains(&format!("camera.txt:{line}")), "{text:?}: {e}");
            }
            assert!(e.contains(needle), "{text:?}: `{needle}` not in {e}");
        }
    }
}
