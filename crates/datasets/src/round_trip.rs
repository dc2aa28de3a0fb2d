//! Round trips for the layout writers: a small dataset held in memory is written in a layout,
//! opened again, and must come back the same (frames pixel for pixel, camera, times, ground
//! truth). Each layout's file runs it on its writer.

use std::path::Path;

use image::GrayImage;
use monocle_camera::{Camera, CameraModel, Distortion, Intrinsics};
use monocle_geometry::WorldFromCamera;
use monocle_io::{IoError, Timestamp};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3};

use crate::{open_dataset, Dataset, Frame, Layout};

/// Six 48x32 frames of a moving camera, in memory.
pub(crate) struct MemoryDataset {
    camera: Camera,
    stamps: Vec<Timestamp>,
    poses: Vec<WorldFromCamera>,
}

impl MemoryDataset {
    /// With `distortion` on a 48x32 camera.
    pub(crate) fn new(distortion: Distortion) -> Self {
        let k = Intrinsics::new(40.0, 41.0, 23.5, 15.5).unwrap();
        let camera = Camera::new(48, 32, k, distortion).unwrap();
        let stamps = (0..6)
            .map(|i| Timestamp::parse(&format!("{}", f64::from(i) * 0.05)).unwrap())
            .collect();
        let poses = (0..6)
            .map(|i| {
                let t = f64::from(i);
                WorldFromCamera::from_isometry(IsometryMatrix3::from_parts(
                    Translation3::new(0.1 * t, -0.02 * t, 0.3 * t),
                    Rotation3::from_euler_angles(0.01 * t, -0.02 * t, 0.03 * t),
                ))
            })
            .collect();
        MemoryDataset {
            camera,
            stamps,
            poses,
        }
    }

    fn image(index: usize) -> GrayImage {
        GrayImage::from_fn(48, 32, |x, y| {
            image::Luma([((x * 5 + y * 9 + index as u32 * 17) % 251) as u8])
        })
    }
}

impl Dataset for MemoryDataset {
    fn layout(&self) -> Layout {
        Layout::Synthetic
    }
    fn len(&self) -> usize {
        self.poses.len()
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
    fn timestamps(&self) -> &[Timestamp] {
        &self.stamps
    }
    fn has_timestamps(&self) -> bool {
        true
    }
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        Some(&self.poses)
    }
    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        Ok(Frame {
            index,
            timestamp: self.stamps[index].clone(),
            image: Self::image(index),
        })
    }
    fn frame_name(&self, index: usize) -> String {
        format!("memory frame {index}")
    }
}

/// A radial-tangential lens the round trips write.
pub(crate) fn radial_tangential() -> Distortion {
    Distortion::RadialTangential {
        k1: -0.05,
        k2: 0.01,
        p1: 0.001,
        p2: -0.0005,
        k3: 0.0,
    }
}

/// A Kannala–Brandt lens the round trips write.
pub(crate) fn kannala_brandt() -> Distortion {
    Distortion::KannalaBrandt {
        k1: 0.01,
        k2: -0.002,
        k3: 0.0005,
        k4: 0.0,
    }
}

/// What a layout keeps of a dataset.
pub(crate) struct Keeps {
    /// The layout `open_dataset` must detect.
    pub layout: Layout,
    /// Whether the ground truth comes back.
    pub ground_truth: bool,
}

/// Writes a [`MemoryDataset`] with `distortion` through `write` into a temporary folder (at
/// `inner` below it), opens it, and checks that it is the same.
pub(crate) fn assert_round_trip(
    distortion: Distortion,
    inner: &str,
    keeps: Keeps,
    write: impl Fn(&dyn Dataset, &Path) -> Result<(), IoError>,
) {
    let original = MemoryDataset::new(distortion);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join(inner);
    write(&original, &dir).unwrap();
    let read = open_dataset(&dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(read.layout(), keeps.layout);
    assert_eq!(read.len(), original.len());
    assert_eq!(read.camera().intrinsics(), original.camera().intrinsics());
    assert_eq!(read.camera().distortion(), original.camera().distortion());
    // Layouts keep times in their own unit and epoch (EuRoC: nanoseconds from a EuRoC-sized
    // epoch): the times since the first frame must be the same up to that unit.
    let (read_t, original_t) = (read.timestamps(), original.timestamps());
    let span = |t: &[Timestamp]| t[t.len() - 1].value() - t[0].value();
    let unit = span(read_t) / span(original_t);
    for (a, b) in read_t.iter().zip(original_t) {
        let since_first = (a.value() - read_t[0].value()) / unit;
        assert!((since_first - b.value()).abs() < 1e-6, "{a} vs {b}");
    }
    for i in 0..original.len() {
        assert_eq!(
            read.frame(i).unwrap().image,
            MemoryDataset::image(i),
            "frame {i}"
        );
    }
    match (keeps.ground_truth, read.ground_truth()) {
        (true, Some(gt)) => {
            for (a, b) in gt.iter().zip(original.poses.iter()) {
                let moved = (a.translation() - b.translation()).norm();
                let turned = (a.rotation().matrix() - b.rotation().matrix()).norm();
                assert!(moved < 1e-6 && turned < 1e-6, "{a:?} vs {b:?}");
            }
        }
        (false, None) => {}
        (want, got) => panic!("ground truth kept: {want}, read back: {}", got.is_some()),
    }
}
