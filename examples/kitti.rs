//! Opens a KITTI sequence ($MONOCLE_DATA/kitti06_first51, or an official sequences/NN folder), prints the camera, and checks every frame against the camera size. The
//! pipeline example of this dataset composes the same loader with `monocle-pipeline` once that
//! crate lands; until then this shows the io side of the composition.
//!
//! `cargo run --release --example kitti -- [PATH]`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::describe("kitti06_first51")
}
