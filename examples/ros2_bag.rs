//! A ROS 2 bag (a folder with `metadata.yaml` and MCAP files, or one `.mcap`): frames from a
//! `sensor_msgs/Image` or `CompressedImage` topic, the camera from the `CameraInfo` beside it,
//! timestamps from the header stamps, exactly in nanoseconds. A ROS 1 `.bag` reads the same way.
//!
//! `cargo run --release --example ros2_bag -- BAG [TOPIC]` (the topic when the bag has several
//! image topics; `monocle info BAG` lists them).

use std::sync::Arc;

use monocle_datasets::{open_dataset_with, Dataset, OpenOptions};
use monocle_pipeline::{FrameStatus, VisualOdometry};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let bag = args.next().ok_or("usage: ros2_bag BAG [TOPIC]")?;
    let options = OpenOptions {
        topic: args.next(),
        ..OpenOptions::default()
    };
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset_with(bag.as_ref(), &options)?);
    println!(
        "{}: {} frames, camera from {}",
        ds.layout(),
        ds.len(),
        ds.camera_source()
    );
    let mut vo = VisualOdometry::new(ds.camera().clone(), Default::default())?;
    let mut lost = 0;
    for i in 0..ds.len() {
        let frame = ds.frame(i)?;
        let r = vo.process(&frame.image)?;
        lost += usize::from(r.status == FrameStatus::Lost);
        if i % 50 == 0 {
            println!(
                "{} {}: {}",
                frame.timestamp,
                r.status.name(),
                r.pose.translation().transpose()
            );
        }
    }
    println!("{} poses, {lost} frames lost", vo.trajectory().len());
    Ok(())
}
