//! Shared by the dataset examples: open a dataset (the given path, or `$MONOCLE_DATA/<name>`),
//! print its camera and ground truth, and decode every frame.

use std::path::PathBuf;

use monocle_io::dataset::{frames, open_dataset};

pub fn describe(default_name: &str) -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let data = std::env::var_os("MONOCLE_DATA")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("../shared/data"));
            data.join(default_name)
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
