//! monocle's `camera.toml`: a distortion model and, optionally, the intrinsics and image size.

use std::path::Path;

use serde::Deserialize;

use monocle_camera::{Distortion, Intrinsics};

use crate::text::read_text;
use crate::IoError;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    intrinsics: Option<IntrinsicsToml>,
    #[serde(default)]
    distortion: Distortion,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IntrinsicsToml {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: Option<u32>,
    height: Option<u32>,
}

/// A whole `camera.toml`: the distortion and, when it has an `[intrinsics]` table, the
/// intrinsics and the image size.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraTomlFile {
    /// From `[intrinsics]` (fx, fy, cx, cy).
    pub intrinsics: Option<Intrinsics>,
    /// From `[intrinsics]` (width, height), when both are given.
    pub resolution: Option<(u32, u32)>,
    /// From `[distortion]`; no distortion when the table is absent.
    pub distortion: Distortion,
}

/// Reads a `camera.toml`, which names the distortion model of an image folder and may hold
/// the intrinsics too (then it is a whole calibration, usable without a `K.txt`), e.g.
///
/// ```toml
/// [intrinsics]                  # optional beside a K.txt
/// fx = 458.654
/// fy = 457.296
/// cx = 367.215
/// cy = 248.375
/// width = 752                   # optional, checked against the frames
/// height = 480
///
/// [distortion]
/// model = "radial-tangential"   # none | radial-tangential | kannala-brandt | vamr-radial
/// k1 = -0.28
/// k2 = 0.07
/// p1 = 0.0002
/// p2 = 0.00002
/// ```
pub fn read_camera_toml(path: &Path) -> Result<Distortion, IoError> {
    parse_camera_toml(path, &read_text(path)?)
}

/// Parses the text of a `camera.toml` (see [`read_camera_toml`]).
pub fn parse_camera_toml(path: &Path, text: &str) -> Result<Distortion, IoError> {
    Ok(parse_camera_toml_file(path, text)?.distortion)
}

/// Parses the text of a `camera.toml` with its optional `[intrinsics]` (see
/// [`read_camera_toml`]).
pub fn parse_camera_toml_file(path: &Path, text: &str) -> Result<CameraTomlFile, IoError> {
    let parsed: CameraToml = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(1);
        // serde buffers the tagged `[distortion]` table, so toml can only point at its
        // header: the line of the key the message names is the one to show.
        let line = key_named_in(e.message())
            .and_then(|key| line_of_key(text, line, |l| l.strip_prefix(key)))
            .or_else(|| {
                let value = value_named_in(e.message())?;
                line_of_key(text, line, |l| {
                    let (_, rhs) = l.split_once('=')?;
                    (rhs.trim() == value).then_some("=")
                })
            })
            .unwrap_or(line);
        IoError::parse(path, line, e.message().to_string())
    })?;
    // serde lets a unit variant carry extra keys; `model = "none"` with `k1` is a mistake
    // (the other models reject unknown keys), so refuse it too.
    if parsed.distortion == Distortion::None {
        let table: toml::Table = toml::from_str(text).unwrap_or_default();
        let extra: Vec<&str> = table
            .get("distortion")
            .and_then(|d| d.as_table())
            .map(|d| {
                d.keys()
                    .map(String::as_str)
                    .filter(|k| *k != "model")
                    .collect()
            })
            .unwrap_or_default();
        if let Some(key) = extra.first() {
            let line = text
                .lines()
                .position(|l| l.trim_start().starts_with(key))
                .map_or(1, |i| i + 1);
            return Err(IoError::parse(
                path,
                line,
                format!("model \"none\" has no coefficients, but `{key}` is given"),
            ));
        }
    }
    let (intrinsics, resolution) = match parsed.intrinsics {
        Some(k) => {
            let line = text
                .lines()
                .position(|l| l.trim_start().starts_with("[intrinsics]"))
                .map_or(1, |i| i + 1);
            let intrinsics = Intrinsics::new(k.fx, k.fy, k.cx, k.cy)
                .map_err(|e| IoError::parse(path, line, e.to_string()))?;
            let resolution = match (k.width, k.height) {
                (Some(w), Some(h)) if w > 0 && h > 0 => Some((w, h)),
                (None, None) => None,
                _ => {
                    return Err(IoError::parse(
                        path,
                        line,
                        "[intrinsics] needs both width and height (positive), or neither",
                    ))
                }
            };
            (Some(intrinsics), resolution)
        }
        None => (None, None),
    };
    Ok(CameraTomlFile {
        intrinsics,
        resolution,
        distortion: parsed.distortion,
    })
}

/// The key a serde message is about: "unknown field `k9`", "missing field `k2`", "invalid
/// type: ... for key `k1`".
fn key_named_in(message: &str) -> Option<&str> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(&message[start..start + len])
}

/// The value a serde type error is about, as a TOML file writes it: `invalid type: string
/// "x", expected f64` gives `"x"`, `invalid type: integer `5`` gives `5`.
fn value_named_in(message: &str) -> Option<String> {
    let rest = message.strip_prefix("invalid type: ")?;
    if let Some(s) = rest.strip_prefix("string \"") {
        return Some(format!("\"{}\"", &s[..s.find('"')?]));
    }
    let start = rest.find('`')? + 1;
    let len = rest[start..].find('`')?;
    Some(rest[start..start + len].to_owned())
}

/// The line (1-based) at or after line `from`, before the next table, whose trimmed text
/// `matches` gives a rest that starts with `=` (a `key = ...` line).
fn line_of_key<'t>(
    text: &'t str,
    from: usize,
    matches: impl Fn(&'t str) -> Option<&'t str>,
) -> Option<usize> {
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .take_while(|(i, l)| *i + 1 == from || !l.trim_start().starts_with('['))
        .find(|(_, l)| {
            matches(l.trim_start()).is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|(i, _)| i + 1)
}

/// The text of a `camera.toml` for a distortion model (the inverse of [`parse_camera_toml`]).
pub fn camera_toml_string(distortion: &Distortion) -> String {
    #[derive(serde::Serialize)]
    struct Out<'a> {
        distortion: &'a Distortion,
    }
    toml::to_string(&Out { distortion }).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_toml_round_trips_and_rejects_unknown_keys() {
        let d = Distortion::KannalaBrandt {
            k1: 0.1,
            k2: -0.01,
            k3: 0.001,
            k4: 0.0,
        };
        let text = camera_toml_string(&d);
        assert_eq!(
            parse_camera_toml(Path::new("camera.toml"), &text).unwrap(),
            d
        );
        let bad = "[distortion]\nmodel = \"vamr-radial\"\nk1 = 1e-7\nk2 = 0.0\nk9 = 1.0\n";
        let e = parse_camera_toml(Path::new("camera.toml"), bad)
            .unwrap_err()
            .to_string();
        // The distortion table is a tagged enum, which serde buffers: the error still points
        // at the key's line, and names the key.
        assert!(e.contains("camera.toml:5") && e.contains("k9"), "{e}");
        let typo = "[intrinsics]\nfx = 1\nfy = 1\ncx = 1\ncy = 1\n\n[distortion]\nmodel = \"radial-tangential\"\nk1 = 0.1\nk2 = \"x\"\np1 = 0\np2 = 0\n";
        let e = parse_camera_toml(Path::new("camera.toml"), typo)
            .unwrap_err()
            .to_string();
        assert!(e.contains("camera.toml:10"), "{e}");
        let none_with_k1 = "[distortion]\nmodel = \"none\"\nk1 = 0.3\n";
        let e = parse_camera_toml(Path::new("camera.toml"), none_with_k1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("camera.toml:3") && e.contains("k1"), "{e}");
        let none = "[distortion]\nmodel = \"none\"\n";
        assert_eq!(
            parse_camera_toml(Path::new("camera.toml"), none).unwrap(),
            Distortion::None
        );
    }
}

#[cfg(test)]
mod shipped_examples {
    use super::*;

    #[test]
    fn every_camera_toml_in_configs_parses() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/cameras");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            read_camera_toml(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
        assert_eq!(n, 5);
    }
}
