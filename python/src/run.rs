//! `monocle.run_folder`: `monocle run` from Python. The same function as the command line's,
//! with the same arguments, so the folder it writes is the one `monocle run` writes, byte for
//! byte; on a thread pool of its own when given a thread count.

use std::path::PathBuf;

use monocle::config_file::Preset;
use monocle::run::RunArgs;
use pyo3::prelude::*;

use crate::convert::value_error;

/// Runs the visual odometry over `dataset` and writes `out` exactly as `monocle run` does
/// (trajectory.tum, trajectory.kitti, map.ply, stats.json, frames.csv, report.html and, with
/// ground truth, eval.json). `config` is a TOML file or `preset` a preset's name (`default`,
/// `fast`); `frames` is `(start, end)`, end exclusive; `threads` runs it on a pool of that
/// many threads (results are the same at any count). `save_map` saves the run's map into
/// that file, `map` starts from a saved one (`monocle run --save-map`, `--map`), and
/// `extend_map` saves the map started from, extended by the run (`--extend-map`). Returns the
/// lines `monocle run` prints.
/// Raises `ValueError` with the command line's message when the run fails.
#[pyfunction]
#[pyo3(signature = (
    dataset, out, *, config = None, preset = None, seed = None, frames = None, camera = None,
    mask = None, topic = None, odometry = None, force = false, threads = None, map = None,
    save_map = None, extend_map = false
))]
#[allow(clippy::too_many_arguments)]
pub fn run_folder(
    py: Python<'_>,
    dataset: PathBuf,
    out: PathBuf,
    config: Option<PathBuf>,
    preset: Option<String>,
    seed: Option<u64>,
    frames: Option<(usize, usize)>,
    camera: Option<PathBuf>,
    mask: Option<PathBuf>,
    topic: Option<String>,
    odometry: Option<PathBuf>,
    force: bool,
    threads: Option<usize>,
    map: Option<PathBuf>,
    save_map: Option<PathBuf>,
    extend_map: bool,
) -> PyResult<Vec<String>> {
    if config.is_some() && preset.is_some() {
        return Err(value_error("give config or preset, not both"));
    }
    let preset = preset
        .map(|name| {
            Preset::named(&name).ok_or_else(|| {
                value_error(format!(
                    "unknown preset {name:?}: expected \"default\" or \"fast\""
                ))
            })
        })
        .transpose()?;
    if let Some((start, end)) = frames {
        if start >= end {
            return Err(value_error(format!("empty frame range {start}..{end}")));
        }
    }
    let pool = match threads {
        Some(0) => return Err(value_error("threads must be at least 1")),
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(value_error)?,
        ),
        None => None,
    };
    let args = RunArgs {
        dataset: Some(dataset),
        live: None,
        poses_to: None,
        topic,
        camera,
        mask,
        config,
        preset,
        out,
        frames: frames.map(|(a, b)| a..b),
        seed,
        bench: false,
        viz: None,
        record: None,
        rerun: None,
        rerun_spawn: false,
        rerun_connect: None,
        odometry,
        viz_every: 1,
        map,
        save_map,
        extend_map,
        force,
    };
    py.detach(|| {
        let mut lines = Vec::new();
        let mut work = || {
            monocle::run::run(&args, false, &mut |line| lines.push(line)).map_err(|e| e.to_string())
        };
        let outcome = match &pool {
            Some(pool) => pool.install(work),
            None => work(),
        };
        outcome.map(|()| lines)
    })
    .map_err(value_error)
}
