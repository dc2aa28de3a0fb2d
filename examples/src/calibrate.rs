//! `monocle calibrate`: a camera from checkerboard views, written as the `K.txt` and
//! `camera.toml` an image folder uses.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use monocle_calib::{
    calibrate, detect_board, Board, CalibOptions, CameraModelKind, Coverage, DetectOptions,
};
use monocle_camera::CameraModel;
use monocle_io::atomic::write_atomic;

use crate::output::{Keep, OutputDir};
use monocle_datasets::open_frames;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use rayon::prelude::*;

/// Arguments of `monocle calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The checkerboard views: an image folder (images/ or a folder of images), a video file
    /// or a ROS bag.
    source: PathBuf,
    /// Inner corners of the board, COLSxROWS (a board of 10x7 squares has 9x6).
    #[arg(long)]
    board: String,
    /// Side of a square in metres.
    #[arg(long)]
    square: f64,
    /// The camera model fitted: pinhole, radial-tangential, fisheye, vamr-radial.
    #[arg(long, default_value = "radial-tangential")]
    model: String,
    /// Use every N-th frame (a video holds many near-identical views).
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// The image topic of a bag with several.
    #[arg(long)]
    topic: Option<String>,
    /// Also fit the radial-tangential r⁶ coefficient k3 (OpenCV's default; left at 0 otherwise,
    /// as ROS's camera_calibration does: it is poorly determined and bends the model toward
    /// the image corners).
    #[arg(long)]
    k3: bool,
    /// Refuse views blurred more than this (σ in pixels).
    #[arg(long, default_value_t = 2.0)]
    max_blur: f64,
    /// Output folder: K.txt, camera.toml, views.csv, coverage.png (claimed before the views
    /// are processed, written whole at the end).
    #[arg(long)]
    out: PathBuf,
    /// Replace files in --out that monocle did not write (a K.txt of your own).
    #[arg(long)]
    force: bool,
}

pub fn run(args: &CalibrateArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (cols, rows) = Board::parse_size(&args.board)?;
    let board = Board::new(cols, rows, args.square)?;
    let model = CameraModelKind::parse(&args.model)?;
    if args.every == 0 {
        return Err("--every must be at least 1".into());
    }
    if !(args.max_blur.is_finite() && args.max_blur > 0.0) {
        return Err(format!("--max-blur {} must be positive", args.max_blur).into());
    }
    let ds = open_frames(&args.source, args.topic.as_deref())?;
    let folder = OutputDir::claim(
        &args.out,
        "--out",
        "monocle calibrate",
        Keep::Subfolders,
        args.force,
    )?;
    let out = folder.path();
    let size = (ds.camera().width(), ds.camera().height());
    let picked: Vec<usize> = (0..ds.len()).step_by(args.every).collect();
    let detect = DetectOptions {
        max_blur: args.max_blur,
        ..DetectOptions::default()
    };
    // Frames decoded in order (videos and bags stream), boards found in parallel.
    let mut outcomes = Vec::with_capacity(picked.len());
    for batch in picked.chunks(16) {
        let frames = batch
            .iter()
            .map(|&i| ds.frame(i))
            .collect::<Result<Vec<_>, _>>()?;
        outcomes.par_extend(
            frames
                .into_par_iter()
                .map(|f| (f.index, detect_board(&f.image, &board, &detect))),
        );
    }
    // The frames where the board was found, and its corners in each.
    let (found, views): (Vec<usize>, Vec<Vec<nalgebra::Point2<f64>>>) = outcomes
        .iter()
        .filter_map(|(i, d)| d.as_ref().ok().map(|d| (*i, d.corners.clone())))
        .unzip();
    let rejected = outcomes.len() - found.len();
    println!(
        "{} frames read, board {cols}x{rows} found in {} ({rejected} refused)",
        outcomes.len(),
        found.len()
    );
    let options = CalibOptions {
        model,
        fit_k3: args.k3,
        ..CalibOptions::default()
    };
    let cal = calibrate(&board, size, &views, &options).map_err(|e| {
        let reasons: Vec<String> = outcomes
            .iter()
            .filter_map(|(i, d)| {
                d.as_ref()
                    .err()
                    .map(|e| format!("{}: {e}", ds.frame_name(*i)))
            })
            .take(5)
            .collect();
        format!(
            "{e}{}",
            if reasons.is_empty() {
                String::new()
            } else {
                format!(" (refused views: {}…)", reasons.join("; "))
            }
        )
    })?;
    let k = cal.camera.intrinsics();
    write_atomic(&out.join("K.txt"), k_txt_string(&k).as_bytes())?;
    let toml = format!(
        "# monocle calibrate: {} views of a {cols}x{rows} board ({} m squares), RMS {:.3} px\n[intrinsics]\nfx = {}\nfy = {}\ncx = {}\ncy = {}\nwidth = {}\nheight = {}\n\n{}",
        cal.views.iter().filter(|v| v.used).count(),
        args.square,
        cal.rms,
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        size.0,
        size.1,
        camera_toml_string(&cal.camera.distortion())
    );
    write_atomic(&out.join("camera.toml"), toml.as_bytes())?;
    let mut csv = String::from("frame,name,status,rms_px\n");
    let mut used = cal.views.iter();
    for (i, outcome) in &outcomes {
        match outcome {
            Err(e) => {
                let _ = writeln!(csv, "{i},{},refused: {e},", ds.frame_name(*i));
            }
            Ok(_) => {
                let v = used.next().expect("one result per found view");
                let status = if v.used { "used" } else { "dropped (outlier)" };
                let _ = writeln!(csv, "{i},{},{status},{:.4}", ds.frame_name(*i), v.rms);
            }
        }
    }
    write_atomic(&out.join("views.csv"), csv.as_bytes())?;
    let kept: Vec<&[nalgebra::Point2<f64>]> = cal
        .views
        .iter()
        .zip(&views)
        .filter(|(v, _)| v.used)
        .map(|(_, c)| c.as_slice())
        .collect();
    let coverage = Coverage::new(size, &kept);
    let png = out.join("coverage.png");
    coverage
        .image()
        .save(&png)
        .map_err(|e| format!("{}: {e}", png.display()))?;
    println!("camera:      {}", cal.camera.describe());
    println!(
        "uncertainty: fx ±{:.2} fy ±{:.2} cx ±{:.2} cy ±{:.2} px (1σ)",
        cal.std[0], cal.std[1], cal.std[2], cal.std[3]
    );
    println!(
        "RMS reprojection error: {:.3} px over {} views",
        cal.rms,
        kept.len()
    );
    for (i, v) in found.iter().zip(&cal.views) {
        println!(
            "  {:<40} {:.3} px{}",
            ds.frame_name(*i),
            v.rms,
            if v.used { "" } else { "  dropped (outlier)" }
        );
    }
    let empty = coverage.empty_regions();
    if coverage.covered() < 0.6 || !empty.is_empty() {
        tracing::warn!(
            "the views cover {:.0} % of the image{}: show the board in the corners and at the edges too, where distortion is strongest (see {})",
            100.0 * coverage.covered(),
            if empty.is_empty() { String::new() } else { format!(", none in the {} part", empty.join(", ")) },
            folder.target().join("coverage.png").display()
        );
    }
    folder.commit()?;
    println!(
        "wrote {} (K.txt, camera.toml, views.csv, coverage.png)",
        args.out.display()
    );
    Ok(())
}
