//! The TUM monocular VO layout, as DSO reads it: `images/` (or `images.zip`) holding
//! `<id>.jpg`, `times.txt` (`id time exposure` per frame) and `camera.txt`:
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
//! but not used. The photometric calibration (`pcalib.txt`, `vignette.png`) and the exposure
//! times are not used either (monocle's KLT works on raw intensities), with a note saying so.
//! The dataset has no per-frame ground truth (only the start and end segments of
//! `groundtruthSync.txt`), so none is read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use monocle_camera::{Camera, Distortion, Intrinsics};

use super::sequence::{check_increasing, list_images, ImageList};
use super::zip_frames::ZipFrames;
use super::{ImageSequence, Layout};
use crate::calib::{parse_numbers, read_text};
use crate::calibration::{named_distortion, resolution};
use crate::image_io::read_dimensions;
use crate::{IoError, Timestamp};

/// Whether `root` looks like a TUM mono VO sequence.
pub(super) fn looks_like_tum_mono(root: &Path) -> bool {
    root.join("camera.txt").is_file()
        && !root.join("K.txt").is_file()
        && root.join("times.txt").is_file()
        && (root.join("images").is_dir() || root.join("images.zip").is_file())
}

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

/// The rows of `times.txt`: each frame's id (its image's file stem) and time, in order.
fn parse_times_with_ids(path: &Path, text: &str) -> Result<Vec<(String, Timestamp)>, IoError> {
    let mut rows: Vec<(String, Timestamp)> = Vec::new();
    let mut stamps = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let (id, time) = match fields.as_slice() {
            [id, time] | [id, time, _] => (*id, *time),
            _ => {
                return Err(IoError::parse(
                    path,
                    i + 1,
                    format!("expected `id time exposure`, found {} fields", fields.len()),
                ))
            }
        };
        if let [_, _, exposure] = fields.as_slice() {
            if !exposure.parse::<f64>().is_ok_and(f64::is_finite) {
                return Err(IoError::parse(
                    path,
                    i + 1,
                    format!("exposure '{exposure}' is not a number"),
                ));
            }
        }
        let t = Timestamp::parse(time).ok_or_else(|| {
            IoError::parse(
                path,
                i + 1,
                format!("'{time}' is not a finite decimal number"),
            )
        })?;
        check_increasing(&stamps, &t, path, i + 1)?;
        stamps.push(t.clone());
        rows.push((id.to_string(), t));
    }
    if rows.is_empty() {
        return Err(IoError::layout(path, "lists no frames"));
    }
    Ok(rows)
}

/// The stem of a file name (`00042` of `images/00042.jpg`).
fn stem(name: &str) -> &str {
    let base = name.rsplit('/').next().unwrap_or(name);
    base.rsplit_once('.').map_or(base, |(s, _)| s)
}

/// The frames named by `rows`, out of `available` (names with their stems); errors when a row
/// names no image, warns about images no row names.
fn pick<'a>(
    times_path: &Path,
    rows: &[(String, Timestamp)],
    available: &'a [String],
    warnings: &mut Vec<String>,
) -> Result<Vec<&'a String>, IoError> {
    let by_stem: HashMap<&str, &String> = available.iter().map(|n| (stem(n), n)).collect();
    let picked = rows
        .iter()
        .map(|(id, _)| {
            by_stem.get(id.as_str()).copied().ok_or_else(|| {
                IoError::layout(
                    times_path,
                    format!("frame `{id}` has no image ({id}.jpg or .png)"),
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if available.len() > picked.len() {
        warnings.push(format!(
            "{}: {} images are not listed in times.txt and are not frames",
            times_path.display(),
            available.len() - picked.len()
        ));
    }
    Ok(picked)
}

/// Opens a TUM mono VO sequence folder.
pub fn open_tum_mono(root: &Path) -> Result<ImageSequence, IoError> {
    let camera_path = root.join("camera.txt");
    let cam = parse_camera_txt(&camera_path, &read_text(&camera_path)?)?;
    let times_path = root.join("times.txt");
    let rows = parse_times_with_ids(&times_path, &read_text(&times_path)?)?;
    let stamps: Vec<Timestamp> = rows.iter().map(|(_, t)| t.clone()).collect();
    let mut warnings = Vec::new();
    let ignored: Vec<&str> = ["pcalib.txt", "vignette.png"]
        .into_iter()
        .filter(|n| root.join(n).is_file())
        .collect();
    if !ignored.is_empty() {
        warnings.push(format!(
            "{}: {} and the exposure times are not used: monocle tracks raw intensities (KLT with a forward-backward check), without photometric calibration",
            root.display(),
            ignored.join(" and ")
        ));
    }
    let (w, h) = cam.size;
    let camera = Camera::new(w, h, cam.intrinsics, cam.distortion)?;
    let source = format!(
        "camera.txt ({}{}{})",
        cam.model,
        if cam.relative { ", relative units" } else { "" },
        cam.rectification
            .as_ref()
            .map(|r| format!(
                "; DSO's rectification `{r}` not used: monocle tracks the original pixels"
            ))
            .unwrap_or_default()
    );
    let check_size = |name: &Path, found: (u32, u32)| {
        if found == (w, h) {
            Ok(())
        } else {
            Err(IoError::FrameSize {
                path: name.to_path_buf(),
                width: w,
                height: h,
                found_width: found.0,
                found_height: found.1,
            })
        }
    };
    let images_dir = root.join("images");
    let seq = if images_dir.is_dir() {
        let listed = list_images(&images_dir, |_| true)?;
        warnings.extend(listed.warnings);
        let names: Vec<String> = listed
            .files
            .iter()
            .map(|p| {
                p.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        let files: Vec<PathBuf> = pick(&times_path, &rows, &names, &mut warnings)?
            .into_iter()
            .map(|n| images_dir.join(n))
            .collect();
        check_size(&files[0], read_dimensions(&files[0])?)?;
        ImageSequence::new(
            Layout::TumMono,
            ImageList { files, warnings },
            camera,
            Some((times_path, stamps)),
            None,
        )?
    } else {
        let archive = Arc::new(ZipFrames::open(&root.join("images.zip"))?);
        let entries: Vec<String> = pick(&times_path, &rows, archive.entries(), &mut warnings)?
            .into_iter()
            .cloned()
            .collect();
        let first = archive.decode(&entries[0])?;
        check_size(&archive.name(&entries[0]), first.dimensions())?;
        ImageSequence::from_archive(
            Layout::TumMono,
            archive,
            entries,
            camera,
            Some((times_path, stamps)),
            warnings,
        )?
    };
    Ok(seq.with_camera_source(source))
}

#[cfg(test)]
#[path = "tum_mono_tests.rs"]
mod tests;
