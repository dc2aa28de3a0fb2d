//! `monocle simulate-odometry` and `render --odometry`: wheel odometry simulated from a
//! ground-truth trajectory (`monocle_fusion::simulate`), labelled as simulated in the file.

use std::path::{Path, PathBuf};

use clap::Args;
use monocle_datasets::{open_dataset, Dataset};
use monocle_fusion::simulate::{odometry_csv, simulate_wheel_odometry, WheelNoise};
use monocle_fusion::FusionConfig;
use monocle_pipeline::WorldFromCamera;
use rand::SeedableRng;

use crate::output::{check_single_file, SingleFile, SIMULATED_ODOMETRY_HEADER};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The noise of the simulated odometry, as command-line options.
#[derive(Debug, Clone, Args)]
pub struct NoiseArgs {
    /// Relative distance noise per frame step (standard deviation).
    #[arg(long, default_value_t = 0.02)]
    pub distance_noise: f64,
    /// Heading random walk per frame step (degrees, standard deviation).
    #[arg(long, default_value_t = 0.2)]
    pub yaw_noise_deg: f64,
    /// Heading drift per metre driven (degrees; unequal wheels).
    #[arg(long, default_value_t = 0.1)]
    pub drift_deg_per_m: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    pub odometry_seed: u64,
}

impl NoiseArgs {
    fn noise(&self) -> Res<WheelNoise> {
        for (name, v) in [
            ("--distance-noise", self.distance_noise),
            ("--yaw-noise-deg", self.yaw_noise_deg),
            ("--drift-deg-per-m", self.drift_deg_per_m),
        ] {
            if !(0.0..1e3).contains(&v) {
                return Err(format!("{name} must be finite and ≥ 0, got {v}").into());
            }
        }
        Ok(WheelNoise {
            distance: self.distance_noise,
            yaw_deg_per_step: self.yaw_noise_deg,
            drift_deg_per_m: self.drift_deg_per_m,
        })
    }
}

/// Arguments of `monocle simulate-odometry`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A dataset with ground truth.
    pub dataset: PathBuf,
    /// The CSV to write (`timestamp,x,y,yaw`, one sample per frame).
    #[arg(long)]
    pub out: PathBuf,
    /// A config whose `[odometry]` section gives the camera's mounting.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Replace a file outside the dataset that monocle did not write (a dataset's own files
    /// are never replaced).
    #[arg(long)]
    pub force: bool,
}

/// Writes simulated odometry for `camera` poses (metres) at `times` to `path`.
pub fn write_simulated(
    path: &Path,
    label: &str,
    camera: &[WorldFromCamera],
    times: &[f64],
    mounting: &FusionConfig,
    args: &NoiseArgs,
) -> Res<()> {
    let noise = args.noise()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.odometry_seed);
    // The ground truth's first pose is the world: poses relative to it.
    let first = camera.first().copied().unwrap_or_default().inverse();
    let relative: Vec<WorldFromCamera> = camera.iter().map(|p| (first * *p).cast()).collect();
    let poses = simulate_wheel_odometry(&relative, mounting, &noise, &mut rng);
    let text = format!(
        "{SIMULATED_ODOMETRY_HEADER}, not a sensor: derived from the ground truth of {label} with distance noise {} (relative), heading random walk {} deg per frame, heading drift {} deg per metre, seed {}\n{}",
        noise.distance,
        noise.yaw_deg_per_step,
        noise.drift_deg_per_m,
        args.odometry_seed,
        odometry_csv(times, &poses)
    );
    Ok(monocle_io::atomic::write_atomic(path, text.as_bytes())?)
}

/// `monocle simulate-odometry`.
pub fn run(args: &SimulateArgs) -> Res<()> {
    let (_, mounting) = crate::config_file::load_configs(
        crate::config_file::ConfigSource::of(args.config.as_deref(), None),
        None,
    )?;
    check_single_file(
        &args.out,
        "--out",
        SingleFile::SimulatedOdometry,
        &[&args.dataset],
        args.force,
    )?;
    let ds = open_dataset(&args.dataset)?;
    let gt = ds.ground_truth().ok_or_else(|| {
        format!(
            "{}: no ground truth to simulate odometry from",
            args.dataset.display()
        )
    })?;
    let times = frame_times(&*ds);
    write_simulated(
        &args.out,
        &args.dataset.display().to_string(),
        gt,
        &times,
        &mounting,
        &args.noise,
    )?;
    println!(
        "wrote simulated odometry for {} frames to {}",
        gt.len(),
        args.out.display()
    );
    Ok(())
}

/// The frames' times in the clock odometry files use: timestamps, or frame indices.
pub fn frame_times(ds: &dyn Dataset) -> Vec<f64> {
    if ds.has_timestamps() {
        ds.timestamps().iter().map(|t| t.value()).collect()
    } else {
        (0..ds.len()).map(|i| i as f64).collect()
    }
}
