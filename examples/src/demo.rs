use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use monocle_datasets::Dataset;
use monocle_run::FrameSource;
use monocle_sim::{Motion, SimConfig, SimSequence};

use crate::config_file::{load_config, ConfigSource};
use crate::output::{Keep, OutputDir};
use crate::run::{run_and_write, Job};

/// Arguments of `monocle demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder for the run's trajectory, map and stats.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Camera motion of the rendered sequence.
    #[arg(long, default_value = "forward")]
    motion: Motion,
    /// Number of frames.
    #[arg(long, default_value_t = 200)]
    frames: usize,
    /// Pipeline configuration (TOML).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Keep the rendered sequence in OUT/dataset (it goes to a temporary folder otherwise).
    #[arg(long)]
    keep_dataset: bool,
    /// Replace files in --out that monocle did not write, or that were edited since.
    #[arg(long)]
    force: bool,
}

/// `monocle demo`; `progress` shows a progress bar.
pub fn run(args: &DemoArgs, progress: bool) -> Result<(), Box<dyn std::error::Error>> {
    let config = load_config(ConfigSource::of(args.config.as_deref(), None), None)?;
    let sim = SimConfig {
        motion: args.motion,
        frames: args.frames,
        ..SimConfig::default()
    };
    let temp = tempfile::tempdir()?;
    // A kept dataset is a rendered folder like `render`'s: written whole, and only over one
    // monocle wrote.
    let kept = args
        .keep_dataset
        .then(|| {
            let dir = args.out.join("dataset");
            OutputDir::claim(
                &dir,
                "--keep-dataset",
                "monocle demo",
                Keep::Nothing,
                args.force,
            )
        })
        .transpose()?;
    let dataset_dir = match &kept {
        Some(k) => k.path().to_path_buf(),
        None => temp.path().join("dataset"),
    };
    if progress {
        println!(
            "rendering {} {} frames ({}x{}) into {} ...",
            sim.frames,
            sim.motion,
            sim.width,
            sim.height,
            kept.as_ref()
                .map_or(dataset_dir.as_path(), |k| k.target())
                .display()
        );
    }
    let seq = SimSequence::new(&sim)?;
    let length = monocle_eval::path_length(seq.poses());
    seq.write_dataset(&dataset_dir)?;
    if crate::interrupt::requested() {
        // The temporary dataset goes with `temp`.
        return Err(crate::interrupt::Interrupted("interrupted while rendering".into()).into());
    }
    let dataset_dir = match kept {
        Some(k) => {
            let target = k.target().to_path_buf();
            k.commit()?;
            target
        }
        None => dataset_dir,
    };
    let ds: Arc<dyn Dataset> = Arc::from(monocle_datasets::open_dataset(&dataset_dir)?);
    let label = format!("rendered {} sequence ({} frames)", sim.motion, sim.frames);
    let (line, output) = run_and_write(Job {
        map: monocle_run::MapUse::default(),
        ds,
        range: 0..usize::MAX,
        config: &config,
        out: &args.out,
        force: args.force,
        source: FrameSource::Prefetch,
        label: &label,
        progress,
        viz: None,
        record: None,
        rerun: None,
        odometry: None,
    })?;
    println!("{line}");
    if output.stopped {
        return Err(crate::run::interrupted(&output, &args.out).into());
    }
    println!("ground-truth path length {length:.2}; the ATE above is after Sim(3) alignment (evo_ape -as)");
    Ok(())
}
