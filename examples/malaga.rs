//! Runs the visual odometry on a Malaga urban extract (default $MONOCLE_DATA/malaga) frame by frame, printing the
//! pose every 50 frames, and its Sim(3)-aligned error against the ground truth.
//!
//! `cargo run --release --example malaga -- [PATH]`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::run_example("malaga")
}
