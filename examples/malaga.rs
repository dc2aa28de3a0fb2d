//! Opens the Malaga extract (its folder, or its *_Images folder), prints the camera, and checks every frame against the camera size.
//! The pipeline example of this dataset composes the same loader with `monocle-pipeline`
//! once that crate lands; until then this shows the io side of the composition.
//!
//! `cargo run --release --example malaga -- [PATH]`

use std::path::PathBuf;

use monocle_io::dataset::{frames, open_dataset};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let data = std::env::var_os("MONOCLE_DATA")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("../shared/data"));
            data.join("malaga")
        });
    let ds = open_dataset(&path)?;
    println!(
        "{}: {} frames, {}",
        ds.layout(),
        ds.len(),
        ds.camera().describe()
    );
    match ds.ground_truth() {
        Some(gt) => println!(
            "ground truth: {} poses, last camera centre {:?}",
            gt.len(),
            gt[gt.len() - 1].centre()
        ),
        None => println!("no ground truth"),
    }
    let decoded = frames(ds.as_ref(), 0..ds.len()).try_fold(0usize, |n, f| f.map(|_| n + 1))?;
    println!("decoded {decoded} frames");
    Ok(())
}
