//! Two crates on their own, as a user who only wants corners and tracks would take them:
//! `monocle-features` finds grid-localised Harris corners, `monocle-tracking` follows them
//! with the pyramidal KLT and its forward–backward check. No camera, no pipeline.
//!
//! `cargo run --release --example klt_only -- FOLDER` (a folder of images, or one holding an
//! `images/` folder).

use std::path::PathBuf;

use monocle_features::{detect_grid, GridParams};
use monocle_tracking::{track, KltParams, Pyramid, TrackStatus};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut root = PathBuf::from(std::env::args().nth(1).ok_or("usage: klt_only FOLDER")?);
    if root.join("images").is_dir() {
        root = root.join("images");
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&root)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    frames.retain(|p| image::ImageFormat::from_path(p).is_ok());
    frames.sort();
    let params = KltParams::default();
    let grid = GridParams::default();
    let first = image::open(frames.first().ok_or("no images")?)?.to_luma8();
    let mut points: Vec<[f32; 2]> = detect_grid(&first, None, &[], &grid)?
        .iter()
        .map(|c| [c.x, c.y])
        .collect();
    let mut previous = Pyramid::new(&first, params.levels as usize);
    println!("frame 0: {} corners", points.len());
    for (i, path) in frames.iter().enumerate().skip(1) {
        let image = image::open(path)?.to_luma8();
        let next = Pyramid::new(&image, params.levels as usize);
        let tracks = track(&previous, &next, &points, None, &params)?;
        points = tracks
            .iter()
            .filter(|t| t.status == TrackStatus::Tracked)
            .map(|t| t.position)
            .collect();
        let kept = points.len();
        // Fill the image up again, away from the points still tracked.
        if kept < 200 {
            points.extend(
                detect_grid(&image, None, &points, &grid)?
                    .iter()
                    .map(|c| [c.x, c.y]),
            );
        }
        println!(
            "frame {i}: {kept} of {} tracked, {} after detection",
            tracks.len(),
            points.len()
        );
        previous = next;
    }
    Ok(())
}
