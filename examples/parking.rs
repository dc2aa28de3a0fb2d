//! Opens the VAMR parking sequence ($MONOCLE_DATA/parking), prints the camera, and checks every frame against the camera size. The
//! pipeline example of this dataset composes the same loader with `monocle-pipeline` once that
//! crate lands; until then this shows the io side of the composition.
//!
//! `cargo run --release --example parking -- [PATH]`

#[path = "common.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    common::describe("parking")
}
