//! Opens any dataset folder (images/ + K.txt, KITTI, Malaga), prints its camera and steps
//! through its frames on a prefetching thread, reporting the mean brightness of each.
//!
//! `cargo run --release --example folder -- PATH`

use std::sync::Arc;

use monocle_io::dataset::{open_dataset, prefetch, Dataset};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: folder PATH")?;
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(path.as_ref())?);
    println!(
        "{}: {} frames, {}",
        ds.layout(),
        ds.len(),
        ds.camera().describe()
    );
    for frame in prefetch(ds.clone(), 0..ds.len(), 4) {
        let frame = frame?;
        let mean = frame.image.iter().map(|&v| v as f64).sum::<f64>() / frame.image.len() as f64;
        println!(
            "frame {:5}  t {:12.6}  mean {:6.2}",
            frame.index, frame.timestamp, mean
        );
    }
    Ok(())
}
