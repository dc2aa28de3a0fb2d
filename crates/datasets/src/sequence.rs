use std::path::{Path, PathBuf};
use std::sync::Arc;

use monocle_geometry::WorldFromCamera;

use crate::frame_names::{extension, last_number_width, natural_cmp, FRAME_EXTENSIONS};
use crate::zip_frames::ZipFrames;
use crate::{Dataset, Frame, Layout};
use monocle_camera::Camera;
use monocle_io::image_io::{read_dimensions, read_gray};
use monocle_io::text::read_text;
use monocle_io::timestamp::check_increasing;

use monocle_io::{IoError, Timestamp};

/// A dataset of image files on disk: every loader builds one of these.
#[derive(Debug, Clone)]
pub struct ImageSequence {
    layout: Layout,
    files: Vec<PathBuf>,
    camera: Camera,
    timestamps: Vec<Timestamp>,
    has_timestamps: bool,
    ground_truth: Option<Vec<WorldFromCamera>>,
    warnings: Vec<String>,
    camera_source: String,
    /// When the frames are entries of an archive: it, and the entry of each frame (`files`
    /// then only name them).
    archive: Option<(Arc<ZipFrames>, Vec<String>)>,
}

/// The frames found in a folder, and what a user should hear about them.
#[derive(Debug, Clone)]
pub(crate) struct ImageList {
    /// The frame files, in natural order.
    pub files: Vec<PathBuf>,
    /// Doubts about the order or the files left out (see [`Dataset::warnings`]).
    pub warnings: Vec<String>,
}

impl ImageSequence {
    /// Assembles a sequence, checking that timestamps and ground truth have one entry per file.
    pub(crate) fn new(
        layout: Layout,
        images: ImageList,
        camera: Camera,
        timestamps: Option<(PathBuf, Vec<Timestamp>)>,
        ground_truth: Option<(PathBuf, Vec<WorldFromCamera>)>,
    ) -> Result<Self, IoError> {
        let ImageList { files, warnings } = images;
        let n = files.len();
        let has_timestamps = timestamps.is_some();
        let timestamps = match timestamps {
            Some((path, t)) => {
                if t.len() != n {
                    return Err(IoError::layout(
                        path,
                        format!("{} timestamps for {n} frames", t.len()),
                    ));
                }
                t
            }
            None => (0..n).map(Timestamp::from_index).collect(),
        };
        let ground_truth = match ground_truth {
            Some((path, g)) => {
                if g.len() != n {
                    return Err(IoError::layout(
                        path,
                        format!("{} poses for {n} frames", g.len()),
                    ));
                }
                Some(g)
            }
            None => None,
        };
        Ok(Self {
            layout,
            files,
            camera,
            timestamps,
            has_timestamps,
            ground_truth,
            warnings,
            camera_source: String::new(),
            archive: None,
        })
    }

    /// A sequence whose frames are the `entries` of `archive` (one per file of `images`).
    pub(crate) fn from_archive(
        layout: Layout,
        archive: Arc<ZipFrames>,
        entries: Vec<String>,
        camera: Camera,
        timestamps: Option<(PathBuf, Vec<Timestamp>)>,
        warnings: Vec<String>,
    ) -> Result<Self, IoError> {
        let files = entries.iter().map(|e| archive.name(e)).collect();
        let images = ImageList { files, warnings };
        let mut seq = Self::new(layout, images, camera, timestamps, None)?;
        seq.archive = Some((archive, entries));
        Ok(seq)
    }

    /// Says where the camera came from (see [`Dataset::camera_source`]).
    pub(crate) fn with_camera_source(mut self, source: impl Into<String>) -> Self {
        self.camera_source = source.into();
        self
    }

    /// Replaces the camera by the user's calibration (`--camera`), which must fit the frames.
    pub(crate) fn with_calibration(
        self,
        calibration: &monocle_io::calibration::Calibration,
    ) -> Result<Self, IoError> {
        let (w, h) = (self.camera.width(), self.camera.height());
        let sourced = crate::camera_source::from_calibration(calibration, w, h)?;
        Ok(Self {
            camera: sourced.camera,
            ..self
        }
        .with_camera_source(sourced.source))
    }

    /// The image files, in frame order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

impl Dataset for ImageSequence {
    fn layout(&self) -> Layout {
        self.layout
    }
    fn len(&self) -> usize {
        self.files.len()
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
    fn timestamps(&self) -> &[Timestamp] {
        &self.timestamps
    }
    fn has_timestamps(&self) -> bool {
        self.has_timestamps
    }
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        self.ground_truth.as_deref()
    }
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
    fn camera_source(&self) -> String {
        self.camera_source.clone()
    }

    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        let path = self.files.get(index).ok_or(IoError::FrameIndex {
            index,
            len: self.files.len(),
        })?;
        let image = match &self.archive {
            Some((archive, entries)) => archive.decode(&entries[index])?,
            None => read_gray(path)?,
        };
        let (w, h) = (self.camera.width(), self.camera.height());
        if image.dimensions() != (w, h) {
            return Err(IoError::FrameSize {
                path: path.clone(),
                width: w,
                height: h,
                found_width: image.width(),
                found_height: image.height(),
            });
        }
        Ok(Frame {
            index,
            timestamp: self.timestamps[index].clone(),
            image,
        })
    }

    fn frame_name(&self, index: usize) -> String {
        self.files
            .get(index)
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| format!("frame {index}"))
    }
}

/// The image files ([`FRAME_EXTENSIONS`]) directly in `dir` whose names pass `keep`, in
/// natural order ([`natural_cmp`]: `2.png` before `10.png`). Hidden files (a leading dot, as
/// macOS's `._x.png` resource forks) are not frames. Errors when there are none. Warns when
/// the frame numbers are written in more than one width (the order then rests on natural
/// order: check it is the intended one), when the frames mix formats, and when files that
/// pass `keep` are left out.
pub(crate) fn list_images(dir: &Path, keep: impl Fn(&str) -> bool) -> Result<ImageList, IoError> {
    let entries = std::fs::read_dir(dir).map_err(|e| IoError::file(dir, e))?;
    let mut files = Vec::new();
    let mut skipped = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| IoError::file(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().to_string();
        if name.starts_with('.') || !keep(&name) {
            continue;
        }
        let is_frame_name = FRAME_EXTENSIONS.contains(&extension(&path).as_str());
        // A frame that cannot be looked at (a broken link, no permission) is an error, never
        // a file left out: leaving it out would renumber every later frame.
        let is_file = match entry.file_type() {
            Ok(t) if t.is_file() => true,
            Ok(t) if t.is_dir() => false,
            _ => {
                match std::fs::metadata(&path) {
                    Ok(m) => m.is_file(),
                    Err(e) if is_frame_name => {
                        let why = if e.kind() == std::io::ErrorKind::NotFound {
                            "a link to a file that does not exist".to_string()
                        } else {
                            e.to_string()
                        };
                        return Err(IoError::layout(
                        &path,
                        format!("{why}: the frames after it would be renumbered; remove or repair it"),
                    ));
                    }
                    Err(_) => false,
                }
            }
        };
        if !is_file {
            continue;
        }
        if is_frame_name {
            files.push(path);
        } else {
            skipped.push(name);
        }
    }
    if files.is_empty() {
        return Err(IoError::layout(
            dir,
            format!("no images ({}) in this folder", FRAME_EXTENSIONS.join(", ")),
        ));
    }
    files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    let mut warnings = Vec::new();
    let name = |p: &PathBuf| {
        p.file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string()
    };
    let widths: std::collections::BTreeSet<usize> = files
        .iter()
        .filter_map(|p| last_number_width(&name(p)))
        .collect();
    if widths.len() > 1 {
        warnings.push(format!(
            "{}: frame numbers are written in {} widths ({} … {}): frames are taken in numeric order; zero-pad the names if that is not the intended order",
            dir.display(),
            widths.len(),
            name(&files[0]),
            name(&files[files.len() - 1]),
        ));
    }
    let formats: std::collections::BTreeSet<String> = files.iter().map(|p| extension(p)).collect();
    if formats.len() > 1 {
        let list: Vec<&str> = formats.iter().map(String::as_str).collect();
        warnings.push(format!(
            "{}: the frames mix formats ({}); all are read as frames",
            dir.display(),
            list.join(", ")
        ));
    }
    if !skipped.is_empty() {
        skipped.sort();
        let shown: Vec<&str> = skipped.iter().take(3).map(String::as_str).collect();
        warnings.push(format!(
            "{}: {} files are not images monocle reads and are not frames ({}{})",
            dir.display(),
            skipped.len(),
            shown.join(", "),
            if skipped.len() > 3 { ", …" } else { "" }
        ));
    }
    Ok(ImageList { files, warnings })
}

/// The size of the first frame: the size of the sequence.
pub(crate) fn first_frame_size(images: &ImageList) -> Result<(u32, u32), IoError> {
    read_dimensions(&images.files[0])
}

/// A frame list with one `timestamp filename` per line and `#` comments (EuRoC's `data.csv`,
/// TUM's `rgb.txt`): `split` cuts a line into its two fields (`expected` describes the line in
/// errors), and the files are relative to `base`. Timestamps must increase and every file must
/// exist; errors name the line.
pub(crate) fn read_frame_list(
    path: &Path,
    base: &Path,
    split: fn(&str) -> Option<(&str, &str)>,
    expected: &str,
) -> Result<(Vec<PathBuf>, Vec<Timestamp>), IoError> {
    let text = read_text(path)?;
    let (mut files, mut stamps) = (Vec::new(), Vec::<Timestamp>::new());
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = |m: String| IoError::parse(path, i + 1, m);
        let (stamp, name) = split(line).ok_or_else(|| bad(format!("expected `{expected}`")))?;
        let t =
            Timestamp::parse(stamp).ok_or_else(|| bad(format!("'{stamp}' is not a timestamp")))?;
        check_increasing(&stamps, &t, path, i + 1)?;
        let file = base.join(name);
        if !file.is_file() {
            return Err(bad(format!(
                "names {}, which does not exist",
                file.display()
            )));
        }
        files.push(file);
        stamps.push(t);
    }
    if files.is_empty() {
        return Err(IoError::layout(path, "lists no frames"));
    }
    Ok((files, stamps))
}
