//! The library behind the `monocle` command-line tool: each subcommand's arguments and the
//! function that carries it out. The binary (`src/main.rs`) parses the command line into
//! these; the Python package's `monocle.run_folder` calls [`run::run`] with the same
//! arguments, so a run from Python writes the folder `monocle run` writes, byte for byte.

pub mod ba;
pub mod calibrate;
pub mod config_file;
pub mod demo;
pub mod eval;
pub mod fusion;
pub mod info;
pub mod interrupt;
mod live;
pub mod odometry;
mod opencv_bench;
mod output;
mod record;
pub mod render;
mod report;
mod report_view;
pub mod run;
mod run_args;
mod run_outputs;
mod viz;
