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
//! `camera.txt` is read by [`monocle_io::calibration::tum_camera_txt`]; lines 3 and 4 of it, the
//! rectification DSO would apply, are shown but not used (monocle tracks through the lens model).
//! The photometric calibration (`pcalib.txt`, `vignette.png`) and the exposure
//! times are not used either (monocle's KLT works on raw intensities), with a note saying so.
//! The dataset has no per-frame ground truth (only the start and end segments of
//! `groundtruthSync.txt`), so none is read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use monocle_camera::Camera;

use crate::sequence::{list_images, ImageList};
use crate::zip_frames::ZipFrames;
use crate::{ImageSequence, Layout};
use monocle_io::calibration::tum_camera_txt::parse_camera_txt;
use monocle_io::image_io::read_dimensions;
use monocle_io::text::read_text;
use monocle_io::timestamp::check_increasing;
use monocle_io::{IoError, Timestamp};
use std::fmt::Write as _;

use monocle_camera::{CameraModel, Distortion};
use monocle_io::atomic::write_atomic;
use monocle_io::image_io::write_png;

use crate::write::write_frames;
use crate::Dataset;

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

/// The exposure [`write_tum_mono`] writes for every frame (milliseconds; monocle reads none).
const EXPOSURE_MS: &str = "10.0";

/// The first line of a TUM mono `camera.txt` for `camera` (absolute units).
fn camera_txt_line(camera: &Camera, dir: &Path) -> Result<String, IoError> {
    let k = camera.intrinsics();
    let base = format!("{} {} {} {}", k.fx, k.fy, k.cx, k.cy);
    Ok(match camera.distortion() {
        Distortion::None => format!("Pinhole {base} 0"),
        Distortion::Fov { omega } => format!("FOV {base} {omega}"),
        Distortion::RadialTangential {
            k1,
            k2,
            p1,
            p2,
            k3: 0.0,
        } => format!("RadTan {base} {k1} {k2} {p1} {p2}"),
        Distortion::KannalaBrandt { k1, k2, k3, k4 } => {
            format!("KannalaBrandt {base} {k1} {k2} {k3} {k4}")
        }
        d => {
            return Err(IoError::layout(
                dir,
                format!("the TUM mono camera.txt cannot hold the {d:?} model (pinhole, FOV, radial-tangential without k3, Kannala-Brandt)"),
            ))
        }
    })
}

/// Writes `dataset` in the TUM mono VO layout into `dir`: `images/<id>.png`, `times.txt`
/// (`id time exposure`) and `camera.txt` (absolute units, no rectification). TUM mono has no
/// per-frame ground truth, so none is written.
pub fn write_tum_mono(dataset: &dyn Dataset, dir: &Path) -> Result<(), IoError> {
    let cam = dataset.camera();
    let camera = format!(
        "{}\n{} {}\nnone\n{} {}\n",
        camera_txt_line(cam, dir)?,
        cam.width(),
        cam.height(),
        cam.width(),
        cam.height()
    );
    let images = dir.join("images");
    std::fs::create_dir_all(&images).map_err(|e| IoError::file(&images, e))?;
    write_atomic(&dir.join("camera.txt"), camera.as_bytes())?;
    let mut times = String::new();
    for (i, t) in dataset.timestamps().iter().enumerate() {
        let _ = writeln!(times, "{i:05} {t} {EXPOSURE_MS}");
    }
    write_atomic(&dir.join("times.txt"), times.as_bytes())?;
    write_frames(dataset, |i, image| {
        write_png(&images.join(format!("{i:05}.png")), image)
    })
}

#[cfg(test)]
#[path = "tum_mono_tests.rs"]
mod tests;

#[cfg(test)]
mod round_trip_tests {
    use monocle_camera::Distortion;

    use crate::round_trip::{assert_round_trip, kannala_brandt, Keeps};
    use crate::Layout;

    #[test]
    fn a_tum_mono_folder_reads_back_what_was_written() {
        for distortion in [
            Distortion::None,
            Distortion::Fov { omega: 0.9 },
            kannala_brandt(),
        ] {
            let keeps = Keeps {
                layout: Layout::TumMono,
                ground_truth: false,
            };
            assert_round_trip(distortion, "sequence_01", keeps, super::write_tum_mono);
        }
    }
}
