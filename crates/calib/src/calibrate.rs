//! The calibration driver: Zhang's closed form, a robust refinement, outlier views dropped,
//! a final least-squares refinement (OpenCV's `calibrateCamera` objective), and a check that
//! the views determine the camera.

use monocle_camera::Camera;
use monocle_optim::RobustLoss;
use nalgebra::{Point2, Rotation3, Vector3};

pub use crate::model_kind::CameraModelKind;
use crate::refine::{refine, view_rms, Params, Refined};
use crate::zhang::poses_from_homographies;
use crate::{homography, zhang_intrinsics, Board, CalibError};
use monocle_camera::Intrinsics;

/// How to calibrate.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibOptions {
    /// The model fitted.
    pub model: CameraModelKind,
    /// Fewest views kept (after outliers are dropped).
    pub min_views: usize,
    /// A view whose RMS error exceeds this many times the median view's (and 0.5 px) is
    /// dropped as an outlier.
    pub outlier_factor: f64,
    /// Levenberg–Marquardt iterations per pass.
    pub max_iterations: usize,
    /// The relative standard deviation of fx or fy beyond which the views are said not to
    /// determine the camera.
    pub max_relative_std: f64,
    /// Fit the radial-tangential model's r⁶ coefficient k3 too. Off by default, as in ROS's
    /// `camera_calibration`: k3 is poorly determined by board views and bends the model
    /// beyond them, toward the image corners where a VO still tracks.
    pub fit_k3: bool,
}

impl CalibOptions {
    /// The number of distortion coefficients fitted.
    pub fn distortion_len(&self) -> usize {
        match self.model {
            CameraModelKind::RadialTangential if !self.fit_k3 => 4,
            m => m.distortion_len(),
        }
    }
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            model: CameraModelKind::RadialTangential,
            min_views: 4,
            outlier_factor: 3.0,
            max_iterations: 100,
            max_relative_std: 0.02,
            fit_k3: false,
        }
    }
}

/// One view's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewResult {
    /// RMS reprojection error of its corners, in pixels (under the final camera).
    pub rms: f64,
    /// Whether it was kept (false: dropped as an outlier).
    pub used: bool,
    /// `camera_from_board`: rotation and translation (metres). For a dropped view, its pose
    /// from the final camera's closed form.
    pub rotation: Rotation3<f64>,
    /// See `rotation`.
    pub translation: Vector3<f64>,
}

/// A calibrated camera and how well it fits.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The camera.
    pub camera: Camera,
    /// RMS reprojection error over the kept views' corners, in pixels.
    pub rms: f64,
    /// Per view given, in order.
    pub views: Vec<ViewResult>,
    /// Standard deviations of fx, fy, cx, cy and the distortion coefficients.
    pub std: Vec<f64>,
}

/// Calibrates a camera of `size` (width, height) from `views`, each the `board`'s corners in
/// one image, row by row (as [`crate::detect_board`] gives them).
pub fn calibrate(
    board: &Board,
    size: (u32, u32),
    views: &[Vec<Point2<f64>>],
    options: &CalibOptions,
) -> Result<Calibration, CalibError> {
    if !(options.outlier_factor.is_finite() && options.outlier_factor > 1.0) {
        return Err(CalibError::Invalid(format!(
            "outlier factor {} must be above 1",
            options.outlier_factor
        )));
    }
    let needed = options.min_views.max(3);
    if views.len() < needed {
        return Err(CalibError::TooFewViews {
            found: views.len(),
            needed,
            hint: "record the board in more positions (10-30 views, tilted, covering the image)"
                .into(),
        });
    }
    if let Some(bad) = views.iter().position(|v| v.len() != board.len()) {
        return Err(CalibError::Invalid(format!(
            "view {bad} has {} corners, the {}x{} board has {}",
            views[bad].len(),
            board.cols,
            board.rows,
            board.len()
        )));
    }
    if views
        .iter()
        .flatten()
        .any(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(CalibError::Invalid("a corner is not finite".into()));
    }
    let points = board.points();
    let plane: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let hs = views
        .iter()
        .map(|v| homography(&plane, v))
        .collect::<Result<Vec<_>, _>>()?;
    // A distorted lens's raw corners need not admit Zhang's pinhole solution (boards that
    // fill a fisheye's view); the starts of their own (below) may still.
    let zhang = zhang_intrinsics(&hs, size).map(|z| z.intrinsics);
    let slices: Vec<&[Point2<f64>]> = views.iter().map(|v| v.as_slice()).collect();
    // Robust first pass: a few bad corners do not pull the camera.
    let first = first_pass(options, size, zhang, &hs, &points, &slices)?;
    let mut median = first.view_rms.clone();
    median.sort_by(f64::total_cmp);
    let median = median[median.len() / 2];
    let limit = (options.outlier_factor * median).max(0.5);
    let used: Vec<bool> = first.view_rms.iter().map(|r| *r <= limit).collect();
    let kept: Vec<usize> = (0..views.len()).filter(|&i| used[i]).collect();
    if kept.len() < needed {
        return Err(CalibError::TooFewViews {
            found: kept.len(),
            needed,
            hint: format!(
                "{} views were dropped as outliers (RMS over {limit:.2} px)",
                views.len() - kept.len()
            ),
        });
    }
    let second = Params {
        poses: kept.iter().map(|&i| first.params.poses[i]).collect(),
        ..first.params.clone()
    };
    let kept_slices: Vec<&[Point2<f64>]> = kept.iter().map(|&i| slices[i]).collect();
    let last = refine(
        second,
        &points,
        &kept_slices,
        RobustLoss::Squared,
        options.max_iterations,
    )?;
    let cam = last.params.build_camera()?;
    for (i, name) in ["fx", "fy"].iter().enumerate() {
        let rel = last.camera_std[i] / last.params.camera[i];
        if !(rel <= options.max_relative_std) {
            return Err(CalibError::Degenerate(format!(
                "{name} is uncertain by {:.1} % (limit {:.1} %): tilt the board more, in different directions, and fill the image",
                100.0 * rel,
                100.0 * options.max_relative_std
            )));
        }
    }
    // Every view's error under the final camera (dropped ones with their first-pass pose).
    let mut results = Vec::with_capacity(views.len());
    let mut next_kept = 0;
    for (i, v) in views.iter().enumerate() {
        let (rotation, translation, rms) = if used[i] {
            let (r, t) = last.params.poses[next_kept];
            let rms = last.view_rms[next_kept];
            next_kept += 1;
            (r, t, rms)
        } else {
            let pose = first.params.poses[i];
            (pose.0, pose.1, view_rms(&cam, &points, v, &pose))
        };
        results.push(ViewResult {
            rms,
            used: used[i],
            rotation,
            translation,
        });
    }
    Ok(Calibration {
        camera: cam,
        rms: last.rms,
        views: results,
        std: last.camera_std,
    })
}

/// The robust first refinement (Huber at 1 px) and its starting point. Zhang's pinhole
/// solution suits a pinhole. A lens with
/// distortion squeezes the board toward the centre (a fisheye's r = f θ < f tan θ, strong
/// barrel distortion alike), so a pinhole fit of its corners can be far off: as OpenCV's
/// `fisheye::calibrate` does, the corners are also mapped to a pinhole's with a guessed
/// equidistant focal length (r ↦ f tan(r / f) about the image centre), and Zhang's solution of
/// those starts the refinement. Of the starts (Zhang's own, except for a fisheye, and the
/// guesses 0.4 to 1.3 times the half diagonal), the one that refines to the best fit is kept;
/// when none does, Zhang's own failure on the raw corners is the error.
fn first_pass(
    options: &CalibOptions,
    size: (u32, u32),
    zhang: Result<Intrinsics, CalibError>,
    hs: &[nalgebra::Matrix3<f64>],
    points: &[nalgebra::Point3<f64>],
    views: &[&[Point2<f64>]],
) -> Result<Refined, CalibError> {
    let (model, n_distortion) = (options.model, options.distortion_len());
    let robust = |params: Params| {
        refine(
            params,
            points,
            views,
            RobustLoss::Huber(1.0),
            options.max_iterations,
        )
    };
    let start = |k: &Intrinsics, hs: &[nalgebra::Matrix3<f64>]| -> Result<Params, CalibError> {
        let mut camera = vec![k.fx, k.fy, k.cx, k.cy];
        camera.extend(std::iter::repeat_n(0.0, n_distortion));
        let params = Params {
            kind: model,
            size,
            camera,
            poses: poses_from_homographies(k, hs)?,
        };
        params.build_camera()?;
        Ok(params)
    };
    if model == CameraModelKind::Pinhole {
        return robust(start(&zhang?, hs)?);
    }
    // k3 nests the model without it: its fit starts (too) from that model's best fit, with
    // k3 = 0, and so never ends worse than it. From the usual starts alone, the r⁶ term can
    // lead the refinement into another minimum.
    let nested = (model == CameraModelKind::RadialTangential && options.fit_k3)
        .then(|| {
            let without = CalibOptions {
                fit_k3: false,
                ..options.clone()
            };
            first_pass(&without, size, zhang.clone(), hs, points, views)
        })
        .and_then(Result::ok);
    let (w, h) = (f64::from(size.0), f64::from(size.1));
    let centre = Point2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let half_diagonal = 0.5 * w.hypot(h);
    let plane: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let mut best: Option<Refined> = None;
    let mut keep = |params: Params| {
        if let Ok(r) = robust(params) {
            if best.as_ref().is_none_or(|b| r.rms < b.rms) {
                best = Some(r);
            }
        }
    };
    // A lens with strong barrel distortion can also lead a pinhole start astray.
    if model != CameraModelKind::Fisheye {
        if let Ok(params) = zhang
            .as_ref()
            .map_err(Clone::clone)
            .and_then(|k| start(k, hs))
        {
            keep(params);
        }
    }
    if let Some(without) = nested {
        let mut params = without.params;
        params.camera.push(0.0);
        keep(params);
    }
    for guess in [0.4, 0.55, 0.7, 0.85, 1.0, 1.3] {
        let f = guess * half_diagonal;
        let pinhole: Option<Vec<Vec<Point2<f64>>>> = views
            .iter()
            .map(|v| {
                v.iter()
                    .map(|p| {
                        let d = p - centre;
                        let r = d.norm();
                        let theta = r / f;
                        if theta >= 1.4 {
                            return None;
                        }
                        let scale = if r > 1e-9 { f * theta.tan() / r } else { 1.0 };
                        Some(centre + d * scale)
                    })
                    .collect()
            })
            .collect();
        let Some(pinhole) = pinhole else { continue };
        let Ok(hs) = pinhole
            .iter()
            .map(|v| homography(&plane, v))
            .collect::<Result<Vec<_>, _>>()
        else {
            continue;
        };
        let Ok(init) = zhang_intrinsics(&hs, size) else {
            continue;
        };
        if let Ok(params) = start(&init.intrinsics, &hs) {
            keep(params);
        }
    }
    match (best, zhang) {
        (Some(best), _) => Ok(best),
        (None, Err(e)) => Err(e),
        (None, Ok(_)) => Err(CalibError::Degenerate(
            "no starting camera could be refined to fit the views".into(),
        )),
    }
}
