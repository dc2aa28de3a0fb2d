//! Runs the visual odometry on the VAMR parking sequence ($MONOCLE_DATA/parking) frame by frame, printing the
//! pose every 50 frames, and its Sim(3)-aligned error against the ground truth.
//!
//! `cargo run --release --example parking -- [PATH]`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::run_example("parking")
}
