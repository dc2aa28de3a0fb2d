//! A video file with a calibration file of another tool (OpenCV YAML, Kalibr, ROS
//! `camera_info`, or monocle's `K.txt` / `camera.toml`): frames streamed through ffmpeg, one
//! in memory at a time. Needs `ffmpeg` and `ffprobe` on `PATH`.
//!
//! `cargo run --release --example video -- VIDEO CALIBRATION`

use std::path::PathBuf;
use std::sync::Arc;

use monocle_datasets::{open_dataset_with, prefetch, Dataset, OpenOptions};
use monocle_pipeline::VisualOdometry;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (video, calibration) = match (args.next(), args.next()) {
        (Some(v), Some(c)) => (PathBuf::from(v), PathBuf::from(c)),
        _ => return Err("usage: video VIDEO CALIBRATION".into()),
    };
    let options = OpenOptions {
        camera: Some(calibration),
        ..OpenOptions::default()
    };
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset_with(&video, &options)?);
    println!(
        "{}: {} frames, {}",
        ds.layout(),
        ds.len(),
        ds.camera().describe()
    );
    let mut vo = VisualOdometry::new(ds.camera().clone(), Default::default())?;
    for frame in prefetch(ds.clone(), 0..ds.len(), 4) {
        vo.process(&frame?.image)?;
    }
    let path: f64 = vo
        .trajectory()
        .windows(2)
        .map(|w| (w[1].translation() - w[0].translation()).norm())
        .sum();
    println!(
        "{} poses, path length {path:.3} (in the units of the first baseline)",
        vo.trajectory().len()
    );
    Ok(())
}
