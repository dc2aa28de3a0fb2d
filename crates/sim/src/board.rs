//! Rendered checkerboard views with exact ground truth, for testing calibration: a printed
//! board of `(cols + 1) x (rows + 1)` squares with a one-square white margin, in front of a
//! gray wall, seen through any camera model, anti-aliased by supersampling (every subpixel's
//! bearing through the model's exact unprojection, cut with the board's plane).
//!
//! Board frame: the first inner corner at the origin, x along a row, y down the columns, z
//! into the board (as `monocle-calib` has it); a view's pose is `camera_from_board`.

use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_geometry::lie::so3_exp;
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::render::gaussian;
use crate::SimError;

/// Subpixels per pixel side.
const SUPERSAMPLE: usize = 4;

/// A checkerboard: inner corners and square side (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardSpec {
    /// Inner corners along a row.
    pub cols: usize,
    /// Inner corners down a column.
    pub rows: usize,
    /// Square side in metres.
    pub square: f64,
}

impl BoardSpec {
    /// The grey level at board-plane point (x, y): squares, the white margin, the wall.
    fn shade(&self, x: f64, y: f64) -> f64 {
        let (i, j) = (
            (x / self.square).floor() as i64,
            (y / self.square).floor() as i64,
        );
        let (c, r) = (self.cols as i64, self.rows as i64);
        if (-1..c).contains(&i) && (-1..r).contains(&j) {
            return if (i + j).rem_euclid(2) == 0 {
                30.0
            } else {
                225.0
            };
        }
        if i >= -2 && i <= c && j >= -2 && j <= r {
            return 225.0;
        }
        110.0
    }

    /// The outline of the squares (the outer corners of the outer squares), in the board frame.
    fn squares_outline(&self) -> [Point3<f64>; 4] {
        let s = self.square;
        let (x1, y1) = (self.cols as f64 * s, self.rows as f64 * s);
        [
            Point3::new(-s, -s, 0.0),
            Point3::new(x1, -s, 0.0),
            Point3::new(-s, y1, 0.0),
            Point3::new(x1, y1, 0.0),
        ]
    }

    /// The inner corners, row by row.
    pub fn corners(&self) -> Vec<Point3<f64>> {
        (0..self.rows)
            .flat_map(|r| {
                (0..self.cols)
                    .map(move |c| Point3::new(c as f64 * self.square, r as f64 * self.square, 0.0))
            })
            .collect()
    }
}

/// A set of views of a board by one camera.
#[derive(Debug, Clone)]
pub struct BoardViews {
    /// The camera.
    pub camera: Camera,
    /// The board.
    pub board: BoardSpec,
    /// Per view, `camera_from_board`.
    pub poses: Vec<(Rotation3<f64>, Vector3<f64>)>,
    /// Each subpixel's bearing (None where the model has none), row-major.
    bearings: Vec<Option<Vector3<f32>>>,
}

impl BoardViews {
    /// `count` views drawn from `seed`: the board tilted up to 35° about its axes and turned up
    /// to 25° in its plane, spread over the image (the view's target cycles over a 3x3 grid of
    /// image regions), the sheet 80-120 % of the image wide before tilt and distortion (less
    /// when it would not fit), every square inside the image (the sheet's white margin may be
    /// cut). Boards that fill the image reach its corners, where the distortion separates
    /// from the focal length and the principal point: they halve the calibration's
    /// uncertainty against boards of half the image's width.
    pub fn new(
        camera: Camera,
        board: BoardSpec,
        count: usize,
        seed: u64,
    ) -> Result<BoardViews, SimError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (w, h) = (camera.width() as f64, camera.height() as f64);
        let k = camera.intrinsics();
        let sheet_width = (board.cols as f64 + 3.0) * board.square;
        let centre = Vector3::new(
            (board.cols as f64 - 1.0) / 2.0 * board.square,
            (board.rows as f64 - 1.0) / 2.0 * board.square,
            0.0,
        );
        let mut poses = Vec::with_capacity(count);
        for v in 0..count {
            let (gx, gy) = ((v % 3) as f64, ((v / 3) % 3) as f64);
            let mut found = None;
            for attempt in 0..200 {
                let spread = if attempt < 100 { 0.3 } else { 0.15 };
                let target = Point2::new(
                    w * (0.5 + spread * (gx - 1.0) + rng.random_range(-0.05..0.05)),
                    h * (0.5 + spread * (gy - 1.0) + rng.random_range(-0.05..0.05)),
                );
                let fraction = rng.random_range(0.8..1.2) * if attempt < 100 { 1.0 } else { 0.7 };
                let distance = k.fx * sheet_width / (fraction * w);
                let tilt = Vector3::new(
                    rng.random_range(-0.6..0.6),
                    rng.random_range(-0.6..0.6),
                    rng.random_range(-0.45..0.45),
                );
                let r = so3_exp(&tilt);
                let Some(bearing) = camera.unproject(&target) else {
                    continue;
                };
                let t = bearing.into_inner() * distance - r * centre;
                let inside = board.squares_outline().iter().all(|p| {
                    let pc = r * p + t;
                    pc.z > 0.05
                        && camera.project(&pc).is_some_and(|q| {
                            q.x > 4.0 && q.y > 4.0 && q.x < w - 5.0 && q.y < h - 5.0
                        })
                });
                if inside {
                    found = Some((r, t));
                    break;
                }
            }
            poses.push(found.ok_or_else(|| {
                SimError::InvalidConfig(format!(
                    "no view {v} keeps the {}x{} board inside the image",
                    board.cols, board.rows
                ))
            })?);
        }
        let (sw, sh) = (
            camera.width() as usize * SUPERSAMPLE,
            camera.height() as usize * SUPERSAMPLE,
        );
        let bearings = (0..sw * sh)
            .into_par_iter()
            .map(|i| {
                let (sx, sy) = ((i % sw) as f64, (i / sw) as f64);
                let px = Point2::new(
                    (sx + 0.5) / SUPERSAMPLE as f64 - 0.5,
                    (sy + 0.5) / SUPERSAMPLE as f64 - 0.5,
                );
                camera.unproject(&px).map(|b| b.into_inner().cast::<f32>())
            })
            .collect();
        Ok(BoardViews {
            camera,
            board,
            poses,
            bearings,
        })
    }

    /// Number of views.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// The true pixel positions of view `v`'s inner corners, row by row.
    pub fn true_corners(&self, v: usize) -> Vec<Point2<f64>> {
        let (r, t) = self.poses[v];
        self.board
            .corners()
            .iter()
            .filter_map(|p| self.camera.project(&(r * p + t)))
            .collect()
    }

    /// Renders view `v` with Gaussian pixel noise of `noise` grey levels (seeded by `seed`),
    /// blurred by a Gaussian of `blur` pixels when positive.
    pub fn render(&self, v: usize, noise: f64, blur: f64, seed: u64) -> GrayImage {
        let (r, t) = self.poses[v];
        let (w, h) = (self.camera.width() as usize, self.camera.height() as usize);
        let sw = w * SUPERSAMPLE;
        let r_inv = r.inverse();
        let origin = -(r_inv * t);
        let mut values: Vec<f64> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let mut sum = 0.0;
                for sy in 0..SUPERSAMPLE {
                    for sx in 0..SUPERSAMPLE {
                        let k = (y * SUPERSAMPLE + sy) * sw + x * SUPERSAMPLE + sx;
                        sum += match self.bearings[k] {
                            Some(b) => {
                                let d = r_inv * b.cast::<f64>();
                                let s = -origin.z / d.z;
                                if d.z.abs() > 1e-12 && s > 0.0 {
                                    self.board.shade(origin.x + s * d.x, origin.y + s * d.y)
                                } else {
                                    110.0
                                }
                            }
                            None => 0.0,
                        };
                    }
                }
                sum / (SUPERSAMPLE * SUPERSAMPLE) as f64
            })
            .collect();
        if blur > 0.0 {
            values = gaussian_blur(&values, w, h, blur);
        }
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed ^ (v as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let pixels = values
            .iter()
            .map(|v| {
                let n = if noise > 0.0 {
                    noise * gaussian(&mut rng)
                } else {
                    0.0
                };
                (v + n).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage::from_raw(w as u32, h as u32, pixels).expect("w x h pixels")
    }
}

fn gaussian_blur(v: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    // One separable pass along (dx, dy), borders clamped.
    let pass = |from: &[f64], dx: isize, dy: isize| -> Vec<f64> {
        let mut out = vec![0.0; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                out[y as usize * w + x as usize] = k
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let o = i as isize - r;
                        let xx = (x + o * dx).clamp(0, w as isize - 1) as usize;
                        let yy = (y + o * dy).clamp(0, h as isize - 1) as usize;
                        c * from[yy * w + xx]
                    })
                    .sum::<f64>()
                    / s;
            }
        }
        out
    };
    pass(&pass(v, 1, 0), 0, 1)
}
