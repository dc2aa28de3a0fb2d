use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use monocle_io::dataset::Dataset;
use monocle_sim::{Motion, SimConfig, SimSequence};

use crate::run::{load_config, run_and_write};

/// Arguments of `monocle demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (default: a temporary folder, removed afterwards).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Camera motion of the rendered sequence.
    #[arg(long, default_value = "forward")]
    motion: Motion,
    /// Number of frames.
    #[arg(long, default_value_t = 200)]
    frames: usize,
    /// Pipeline configuration (TOML).
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn run(args: &DemoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let config = load_config(args.config.as_deref(), None)?;
    let sim = SimConfig {
        motion: args.motion,
        frames: args.frames,
        ..SimConfig::default()
    };
    let temp;
    let out = match &args.out {
        Some(p) => p.clone(),
        None => {
            temp = tempfile::tempdir()?;
            temp.path().to_path_buf()
        }
    };
    println!(
        "rendering {} {} frames ({}x{}) ...",
        sim.frames, sim.motion, sim.width, sim.height
    );
    let seq = SimSequence::new(&sim)?;
    let dataset_dir = out.join("dataset");
    seq.write_dataset(&dataset_dir)?;
    let ds: Arc<dyn Dataset> = Arc::from(monocle_io::open_dataset(&dataset_dir)?);
    let line = run_and_write(ds, 0..usize::MAX, &config, &out.join("run"))?;
    println!("{line}");
    Ok(())
}
