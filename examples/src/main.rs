//! `monocle`: the command-line tool of the monocle visual-odometry library.

use monocle::{ba, calibrate, demo, eval, info, interrupt, odometry, render, run};

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Monocular visual odometry: camera trajectory and sparse map from one camera's images.
#[derive(Debug, Parser)]
#[command(name = "monocle", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More log output on stderr (-v: events such as initialisation, -vv: every BA).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// No progress bar and no warnings; only the results and errors.
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a synthetic sequence with exact ground truth into OUT_DIR (images/, K.txt,
    /// poses.txt, times.txt, and camera.toml for distorted cameras).
    Render(render::RenderArgs),
    /// Describe a dataset: detected layout, frame count, resolution, camera, ground truth; and
    /// decode every frame to check it (unless --quick).
    Info(info::InfoArgs),
    /// Calibrate a camera from checkerboard views (an image folder, a video or a bag): writes
    /// the K.txt and camera.toml an image folder uses, per-view errors and a coverage map.
    Calibrate(calibrate::CalibrateArgs),
    /// Solve a bundle-adjustment problem in the BAL format and print the initial and final
    /// cost, the iterations and the time (camera intrinsics are held fixed).
    Ba(ba::BaArgs),
    /// Run the visual odometry over a dataset and write trajectory.tum, trajectory.kitti,
    /// map.ply and stats.json (and the Sim(3)-aligned error when it has ground truth).
    Run(Box<run::RunArgs>),
    /// Render a synthetic sequence, run the visual odometry on it and print the trajectory
    /// error against its exact ground truth.
    Demo(demo::DemoArgs),
    /// Write wheel odometry simulated from a dataset's ground truth (labelled as simulated in
    /// the file), to try `run --odometry` on sequences without a real one.
    SimulateOdometry(odometry::SimulateArgs),
    /// Evaluate a trajectory against a reference: ATE after Umeyama alignment, RPE per frame
    /// and over windows, KITTI-devkit segment errors, the scale. Reads TUM, KITTI and EuRoC.
    Eval(eval::EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let level = match (cli.quiet, cli.verbose) {
        (true, _) => tracing::Level::ERROR,
        (false, 0) => tracing::Level::WARN,
        (false, 1) => tracing::Level::INFO,
        _ => tracing::Level::DEBUG,
    };
    tracing_subscriber::fmt()
        .with_max_level(level)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    interrupt::install();
    let result = match cli.command {
        Command::Render(args) => render::run(&args),
        Command::Info(args) => info::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Ba(args) => ba::run(&args),
        Command::Run(args) => run::run(&args, !cli.quiet, &mut |line| println!("{line}")),
        Command::Demo(args) => demo::run(&args, !cli.quiet),
        Command::Eval(args) => eval::run(&args),
        Command::SimulateOdometry(args) => odometry::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<interrupt::Interrupted>() => {
            eprintln!("monocle: {e}");
            ExitCode::from(interrupt::EXIT_CODE)
        }
        Err(e) => {
            eprintln!("monocle: error: {e}");
            ExitCode::FAILURE
        }
    }
}
