//! The streaming library API on frames the caller decodes itself: no dataset reader, only a
//! camera built from four numbers and images decoded with the `image` crate, as an
//! application that owns its camera driver would feed monocle.
//!
//! `cargo run --release --example streaming -- FOLDER` (a folder of images/ and K.txt, as
//! `monocle render` writes it).

use std::path::PathBuf;

use monocle_camera::{Camera, Intrinsics};
use monocle_pipeline::{PipelineConfig, VisualOdometry};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::args().nth(1).ok_or("usage: streaming FOLDER")?);
    // K.txt: three rows of three numbers, fx 0 cx / 0 fy cy / 0 0 1.
    let k: Vec<f64> = std::fs::read_to_string(root.join("K.txt"))?
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    if k.len() != 9 {
        return Err(format!("K.txt: expected 9 numbers, found {}", k.len()).into());
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(root.join("images"))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    frames.sort();
    let first = image::open(frames.first().ok_or("no images")?)?.to_luma8();
    let camera = Camera::pinhole(
        first.width(),
        first.height(),
        Intrinsics::new(k[0], k[4], k[2], k[5])?,
    )?;
    let mut vo = VisualOdometry::new(camera, PipelineConfig::default())?;
    for (i, path) in frames.iter().enumerate() {
        let image = image::open(path)?.to_luma8();
        let r = vo.process(&image)?;
        if i % 25 == 0 {
            let c = r.pose.translation();
            println!(
                "frame {i:4} {:13} at ({:7.3} {:7.3} {:7.3}), {} keypoints",
                r.status.name(),
                c.x,
                c.y,
                c.z,
                r.keypoints
            );
        }
    }
    // The trajectory so far, adjusted by the last bundle adjustment, and the map.
    println!(
        "{} poses, {} landmarks",
        vo.trajectory().len(),
        vo.landmarks().count()
    );
    Ok(())
}
