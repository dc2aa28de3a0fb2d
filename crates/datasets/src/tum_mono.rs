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
//! `camera.txt` is read by [`crate::calibration::tum_camera_txt`]; lines 3 and 4 of it, the
//! rectification DSO would apply, are shown but not used (monocle tracks through the lens model).
//! The photometric calibration (`pcalib.txt`, `vignette.png`) and the exposure
//! times are not used either (monocle's KLT works on raw intensities), with a note saying so.
//! The dataset has no per-frame ground truth (only the start and end segments of
//! `groundtruthSync.txt`), so none is read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use monocle_camera::Camera;

use super::sequence::{check_increasing, list_images, ImageList};
use super::zip_frames::ZipFrames;
use super::{ImageSequence, Layout};
use crate::calibration::tum_camera_txt::parse_camera_txt;
use crate::image_io::read_dimensions;
use crate::text::read_text;
use crate::{IoError, Timestamp};

/// Whether `root` looks like a TUM mono VO sequence.
pub(super) fn looks_like_tum_mono(root: &Path) -> bool {
    root.join("camera.txt").is_file()
        && !root.join("K.txt").is_file()
        && root.join("times.txt").is_file()
        && (root.join("images").is_dir() || root.join("images.zip").is_file())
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
