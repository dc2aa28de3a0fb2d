use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use monocle_camera::CameraModel;
use monocle_datasets::{open_dataset_with, prefetch, Dataset, OpenOptions};

/// Arguments of `monocle info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The dataset: a folder in any layout `monocle run` reads, a video file or a ROS bag.
    dataset: PathBuf,
    /// A calibration file that replaces the dataset's camera (as `monocle run --camera`).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// A mask image replacing DATASET/mask.png (as `monocle run --mask`).
    #[arg(long)]
    mask: Option<PathBuf>,
    /// The image topic of a bag with several (as `monocle run --topic`).
    #[arg(long)]
    topic: Option<String>,
    /// Read only the metadata and the first frame's header; do not decode every frame.
    #[arg(long)]
    quick: bool,
}

pub fn run(args: &InfoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let options = OpenOptions {
        camera: args.camera.clone(),
        mask: args.mask.clone(),
        topic: args.topic.clone(),
    };
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset_with(&args.dataset, &options)?);
    for warning in ds.warnings() {
        tracing::warn!("{warning}");
    }
    let cam = ds.camera();
    println!("dataset:      {}", args.dataset.display());
    println!("layout:       {}", ds.layout());
    println!("frames:       {}", ds.len());
    if !ds.bag_topics().is_empty() {
        println!("topics:");
        for t in ds.bag_topics() {
            println!("  {:<40} {:<36} {:>7}", t.topic, t.msg_type, t.count);
        }
    }
    println!("resolution:   {}x{}", cam.width(), cam.height());
    println!("camera:       {}", cam.describe());
    if let Some(m) = ds.mask() {
        let used = m.iter().filter(|p| **p >= 128).count();
        println!(
            "mask:         yes ({:.1} % of the image used)",
            100.0 * used as f64 / m.len().max(1) as f64
        );
    }
    let source = ds.camera_source();
    if !source.is_empty() {
        println!("calibration:  {source}");
    }
    let k = cam.intrinsics();
    println!(
        "intrinsics:   fx {} fy {} cx {} cy {}",
        k.fx, k.fy, k.cx, k.cy
    );
    let t = ds.timestamps();
    if ds.has_timestamps() && t.len() > 1 {
        let span = t[t.len() - 1].value() - t[0].value();
        // Frame steps of a million units or more are nanoseconds (EuRoC), else seconds.
        let seconds = if span / (t.len() - 1) as f64 >= 1e6 {
            span * 1e-9
        } else {
            span
        };
        println!(
            "timestamps:   yes ({} to {}: {:.3} s, {:.2} Hz)",
            t[0],
            t[t.len() - 1],
            seconds,
            (t.len() - 1) as f64 / seconds.max(1e-12)
        );
    } else {
        println!("timestamps:   no (frame index)");
    }
    match ds.ground_truth() {
        Some(gt) => {
            let length = monocle_eval::path_length(gt);
            println!(
                "ground truth: yes ({} poses, path {:.2} m)",
                gt.len(),
                length
            );
        }
        None => println!("ground truth: no"),
    }
    if !args.quick {
        let mut checked = 0;
        for frame in prefetch(ds.clone(), 0..ds.len(), 8) {
            frame?;
            checked += 1;
        }
        println!(
            "decoded:      {checked} frames, all {}x{}",
            cam.width(),
            cam.height()
        );
    }
    Ok(())
}
