//! A [`monocle_pipeline::VisualOdometry`] driven over a [`monocle_datasets::Dataset`]: the frames
//! read ahead on a thread of their own or preloaded ([`FrameSource`]), every frame's result
//! kept, the trajectory with the dataset's timestamps, and a way to stop after any frame
//! ([`run_dataset_from`]); a live source's frames as they arrive ([`run_live`]); and what a
//! run reports ([`RunStats`], `stats.json`'s schema).
//!
//! The pipeline knows no files; this crate is where frames come from files.

mod live;
pub mod run;
mod stats;
mod time_stats;

pub use live::{run_live, LiveOutput};
pub use run::{
    run_dataset, run_dataset_from, run_dataset_with, FrameSource, KeyframeTimes, MapUse, RunError,
    RunOutput,
};
pub use stats::{AccuracyStats, LoopClosureCostStats, RunStats, StageStats};
pub use time_stats::TimeStats;
