//! Runs the visual odometry on any dataset folder (images/ + K.txt, KITTI, Malaga) given on
//! the command line, and compares with its ground truth if it has one.
//!
//! `cargo run --release --example folder -- PATH`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if std::env::args().nth(1).is_none() {
        return Err("usage: folder PATH".into());
    }
    common::run_example("")
}
