//! A KITTI odometry sequence through the library: the dataset opened by its layout, frames
//! decoded ahead on a thread of their own (`prefetch`), the pipeline fed frame by frame, and
//! the trajectory compared with KITTI's poses.
//!
//! `cargo run --release --example kitti -- PATH` (default `$MONOCLE_DATA/kitti06_first51`);
//! `PATH` is `dataset/sequences/NN` of the KITTI odometry benchmark, or any folder monocle reads.

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::run_example("kitti06_first51")
}
