//! Runs the visual odometry on a KITTI odometry sequence (default $MONOCLE_DATA/kitti06_first51) frame by frame, printing the
//! pose every 50 frames, and its Sim(3)-aligned error against the ground truth.
//!
//! `cargo run --release --example kitti -- [PATH]`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::run_example("kitti06_first51")
}
