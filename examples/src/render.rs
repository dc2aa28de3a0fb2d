use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::output::{Keep, OutputDir};
use clap::Args;
use monocle_datasets::{BagFormat, BagImages};
use monocle_sim::{CameraPreset, Motion, SimConfig, SimSequence};

/// Arguments of `monocle render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Camera motion: forward, sideways, rotation, stop-and-go, handheld, or loop (a closed
    /// circuit driven twice, a quarter metre of circuit per frame: 2 000 frames, 500 m).
    #[arg(long, default_value = "forward")]
    motion: Motion,
    /// Number of frames.
    #[arg(long, default_value_t = 200)]
    frames: usize,
    /// Render frames FROM..TO (TO excluded) black, as a covered lens: the ground truth goes on
    /// through them.
    #[arg(long, value_name = "FROM..TO", value_parser = crate::run_args::parse_range)]
    blackout: Option<std::ops::Range<usize>>,
    /// Image width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Camera model: pinhole, radial-tangential, fisheye, vamr-radial.
    #[arg(long, default_value = "pinhole")]
    camera: CameraPreset,
    /// Gaussian pixel noise, standard deviation in grey levels.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Seed of the scene, the hand-held shake and the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The layout written: `folder` (images/ + K.txt), `euroc` (mav0/cam0/…, with a
    /// EuRoC-like, non-identity T_BS and the body's ground truth), `tum-rgbd` (rgb.txt,
    /// rgb/, groundtruth.txt, and a K.txt beside them), `tum-mono` (images/, times.txt,
    /// camera.txt), `video` (clip.mkv, lossless FFV1, + K.txt and poses.txt; needs ffmpeg),
    /// `ros1` (sequence.bag + poses.txt) or `ros2` (the folder is a ROS 2 MCAP bag).
    #[arg(long, value_enum, default_value = "folder")]
    layout: RenderLayout,
    /// How a bag (`--layout ros1|ros2`) carries the frames: `mono8` (sensor_msgs/Image), `png`
    /// or `jpeg` (sensor_msgs/CompressedImage).
    #[arg(long, value_enum, default_value = "mono8")]
    bag_images: BagImagesArg,
    /// Also write `odometry.csv`: wheel odometry simulated from the ground truth (meant for
    /// the ground motions: forward, sideways, stop-and-go).
    #[arg(long)]
    odometry: bool,
    #[command(flatten)]
    odometry_noise: crate::odometry::NoiseArgs,
    /// Render checkerboard views instead, for `monocle calibrate`: the board's inner corners
    /// COLSxROWS (`--frames` views, `--square` metres, the `--camera` model): images/ plus the
    /// true camera in truth/K.txt and truth/camera.toml.
    #[arg(long)]
    board: Option<String>,
    /// Square side of `--board`, metres.
    #[arg(long, default_value_t = 0.04)]
    square: f64,
    /// Gaussian blur of the board views, σ in pixels (0: sharp).
    #[arg(long, default_value_t = 0.0)]
    blur: f64,
    /// Replace files in OUT_DIR that monocle did not write (an existing dataset's, or ones
    /// edited since it rendered them). Without it, such a folder is refused.
    #[arg(long)]
    force: bool,
    /// Output folder (created if needed; written whole, beside it, and put in place at the
    /// end).
    out_dir: PathBuf,
}

/// The layouts `render` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderLayout {
    /// images/ + K.txt (+ poses.txt, times.txt, camera.toml).
    Folder,
    /// EuRoC / ASL.
    Euroc,
    /// TUM RGB-D, with a K.txt beside rgb.txt.
    TumRgbd,
    /// TUM mono VO (DSO's format): images/, times.txt, camera.txt (no ground truth, as the
    /// dataset has none per frame).
    TumMono,
    /// A lossless video (FFV1 in clip.mkv, gray) with K.txt and poses.txt: needs ffmpeg.
    Video,
    /// A ROS 1 bag, sequence.bag, with poses.txt beside.
    Ros1,
    /// A ROS 2 bag folder (metadata.yaml + MCAP), with poses.txt in it.
    Ros2,
}

/// How a rendered bag carries its frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BagImagesArg {
    /// sensor_msgs/Image, mono8.
    Mono8,
    /// sensor_msgs/CompressedImage, PNG.
    Png,
    /// sensor_msgs/CompressedImage, JPEG (quality 95).
    Jpeg,
}

impl From<BagImagesArg> for BagImages {
    fn from(a: BagImagesArg) -> BagImages {
        match a {
            BagImagesArg::Mono8 => BagImages::Mono8,
            BagImagesArg::Png => BagImages::Png,
            BagImagesArg::Jpeg => BagImages::Jpeg,
        }
    }
}

/// The `T_BS` of rendered EuRoC layouts: close to EuRoC cam0's (the camera about 90° about the
/// body's z, a few centimetres off its centre), exact as a rotation.
pub fn euroc_body_from_camera() -> monocle_pipeline::WorldFromCamera {
    monocle_pipeline::WorldFromCamera::from_parts(
        nalgebra::Rotation3::from_euler_angles(0.0038, -0.0258, 1.5559),
        nalgebra::Vector3::new(-0.0216, -0.0647, 0.0098),
    )
}

/// Renders `--board` views into `out_dir`.
fn render_board(
    args: &RenderArgs,
    size: &str,
    out_dir: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let (cols, rows) = monocle_calib::Board::parse_size(size)?;
    let board = monocle_calib::Board::new(cols, rows, args.square)?;
    let usable = |v: f64| v.is_finite() && v >= 0.0;
    if !(usable(args.blur) && usable(args.noise)) {
        return Err("--blur and --noise must be non-negative".into());
    }
    let camera = args.camera.camera(args.width, args.height)?;
    let spec = monocle_sim::BoardSpec {
        cols: board.cols,
        rows: board.rows,
        square: board.square,
    };
    let views = monocle_sim::BoardViews::new(camera.clone(), spec, args.frames, args.seed)?;
    let images = out_dir.join("images");
    let truth = out_dir.join("truth");
    std::fs::create_dir_all(&images)?;
    std::fs::create_dir_all(&truth)?;
    use monocle_camera::CameraModel;
    monocle_io::atomic::write_atomic(
        &truth.join("K.txt"),
        monocle_io::calibration::k_txt_string(&camera.intrinsics()).as_bytes(),
    )?;
    monocle_io::atomic::write_atomic(
        &truth.join("camera.toml"),
        monocle_io::calibration::camera_toml_string(&camera.distortion()).as_bytes(),
    )?;
    for v in 0..views.len() {
        let img = views.render(v, args.noise, args.blur, args.seed);
        monocle_io::image_io::write_png(&images.join(format!("{v:05}.png")), &img)?;
    }
    println!(
        "rendered {} views of a {cols}x{rows} board ({}) to {}",
        views.len(),
        camera.describe(),
        args.out_dir.display()
    );
    Ok(())
}

pub fn run(args: &RenderArgs) -> Result<(), Box<dyn std::error::Error>> {
    let folder = OutputDir::claim(
        &args.out_dir,
        "OUT_DIR",
        "monocle render",
        Keep::Nothing,
        args.force,
    )?;
    match &args.board {
        Some(size) => render_board(args, size, folder.path())?,
        None => render_sequence(args, folder.path())?,
    }
    folder.commit()
}

/// Renders the sequence into `out_dir`.
fn render_sequence(args: &RenderArgs, out_dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let config = SimConfig {
        motion: args.motion,
        frames: args.frames,
        width: args.width,
        height: args.height,
        camera: args.camera,
        noise_sigma: args.noise,
        seed: args.seed,
        blackout: args.blackout.clone(),
        ..SimConfig::default()
    };
    let start = Instant::now();
    let seq = SimSequence::new(&config)?;
    if args.odometry && args.layout != RenderLayout::Folder {
        return Err(
            "--odometry writes the folder layout's odometry.csv: use --layout folder".into(),
        );
    }
    match args.layout {
        RenderLayout::Folder => seq.write_dataset(out_dir)?,
        RenderLayout::Euroc => {
            monocle_datasets::write_euroc(&seq, out_dir, &euroc_body_from_camera())?
        }
        RenderLayout::TumRgbd => monocle_datasets::write_tum_rgbd(&seq, out_dir)?,
        RenderLayout::TumMono => monocle_datasets::write_tum_mono(&seq, out_dir)?,
        RenderLayout::Video => monocle_datasets::write_video(&seq, out_dir, config.fps)?,
        RenderLayout::Ros1 => {
            let images = args.bag_images.into();
            monocle_datasets::write_bag(&seq, out_dir, BagFormat::Ros1, images)?
        }
        RenderLayout::Ros2 => {
            let images = args.bag_images.into();
            monocle_datasets::write_bag(&seq, out_dir, BagFormat::Ros2, images)?
        }
    }
    if args.odometry {
        let times = crate::odometry::frame_times(&seq);
        crate::odometry::write_simulated(
            &out_dir.join("odometry.csv"),
            &format!("a rendered {} sequence", config.motion),
            seq.poses(),
            &times,
            &monocle_fusion::FusionConfig::default(),
            &args.odometry_noise,
        )?;
    }
    println!(
        "rendered {} {} frames ({}x{}, {}) to {} in {:.2} s",
        config.frames,
        config.motion,
        config.width,
        config.height,
        config.camera.name(),
        args.out_dir.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
