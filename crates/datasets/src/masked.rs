//! A dataset with a mask: white pixels are used, black ones never yield corners or tracks.

use std::path::Path;

use image::GrayImage;
use monocle_camera::Camera;
use monocle_geometry::WorldFromCamera;

use crate::{Dataset, Frame, Layout};
use monocle_io::image_io::read_gray;
use monocle_io::{IoError, Timestamp};

/// `inner` with the mask read from a file.
pub(super) struct Masked {
    inner: Box<dyn Dataset>,
    mask: GrayImage,
}

impl std::fmt::Debug for Masked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Masked")
            .field("layout", &self.inner.layout())
            .field("mask", &self.mask.dimensions())
            .finish()
    }
}

impl Masked {
    /// Reads the mask (any image; gray levels of 128 and above are white) and checks it
    /// against the frames: their size, and some white.
    pub(super) fn new(inner: Box<dyn Dataset>, path: &Path) -> Result<Self, IoError> {
        let (w, h) = (inner.camera().width(), inner.camera().height());
        let mask = read_mask(path, w, h)?;
        Ok(Self { inner, mask })
    }
}

/// Reads a mask for frames of `width` x `height` (any image; gray levels of 128 and above
/// are white) and checks it: the frames' size, and some white.
pub fn read_mask(path: &Path, width: u32, height: u32) -> Result<GrayImage, IoError> {
    let mask = read_gray(path)?;
    if mask.dimensions() != (width, height) {
        return Err(IoError::FrameSize {
            path: path.to_path_buf(),
            width,
            height,
            found_width: mask.width(),
            found_height: mask.height(),
        });
    }
    if mask.iter().all(|p| *p < 128) {
        return Err(IoError::layout(
            path,
            "the mask is black everywhere: it leaves nothing to track (white pixels are used)",
        ));
    }
    Ok(mask)
}

impl Dataset for Masked {
    fn layout(&self) -> Layout {
        self.inner.layout()
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn camera(&self) -> &Camera {
        self.inner.camera()
    }
    fn timestamps(&self) -> &[Timestamp] {
        self.inner.timestamps()
    }
    fn has_timestamps(&self) -> bool {
        self.inner.has_timestamps()
    }
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }
    fn bag_topics(&self) -> &[monocle_rosbag::TopicSummary] {
        self.inner.bag_topics()
    }
    fn camera_source(&self) -> String {
        self.inner.camera_source()
    }
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        self.inner.ground_truth()
    }
    fn mask(&self) -> Option<&GrayImage> {
        Some(&self.mask)
    }
    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        self.inner.frame(index)
    }
    fn frame_name(&self, index: usize) -> String {
        self.inner.frame_name(index)
    }
}
