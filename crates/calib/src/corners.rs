//! Checkerboard inner corners: saddle points of the smoothed image (where the Hessian's
//! determinant is negative, as at every X-junction of a checkerboard), kept where a ring around
//! them changes between dark and bright exactly four times, refined to subpixel accuracy by the
//! gradient-orthogonality condition (Förstner and Gülch, "A Fast Operator for Detection and
//! Precise Location of Distinct Points, Corners and Centres of Circular Features", 1987; the
//! method of OpenCV's `cornerSubPix`), then ordered into the board's grid.

use image::GrayImage;
use nalgebra::{Matrix2, Point2, Vector2};

use crate::grid::order_grid;
use crate::Board;

/// How corners are detected.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectOptions {
    /// Views blurred more than this (the standard deviation, in pixels, of a Gaussian blur that
    /// would widen a sharp edge as much) are refused.
    pub max_blur: f64,
    /// Radius in pixels of the ring that tells an X-junction from other corners; squares must
    /// be larger than about twice it in the image.
    pub ring_radius: f64,
    /// A saddle is a candidate when its strength reaches this share of the strongest one's.
    pub min_relative_strength: f64,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            max_blur: 2.0,
            ring_radius: 5.0,
            min_relative_strength: 0.03,
        }
    }
}

/// A board found in a view.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The inner corners, row by row (see [`crate::Board::points`]), in pixels (the centre of
    /// the top-left pixel is (0, 0)).
    pub corners: Vec<Point2<f64>>,
    /// The view's estimated blur, as the σ of a Gaussian in pixels (median over its corners).
    pub blur: f64,
}

/// Why a view gave no board.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejected {
    /// Nothing like the board's corners.
    NotFound,
    /// X-junctions were found but not the whole board (cut by the image border, or hidden).
    Partial {
        /// How many corners were seen.
        seen: usize,
        /// How many the board has.
        expected: usize,
    },
    /// The board was found but blurred (motion or focus).
    Blurred {
        /// Its blur, σ in pixels.
        blur: f64,
        /// The limit.
        limit: f64,
    },
}

impl std::fmt::Display for Rejected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejected::NotFound => f.write_str("no board found"),
            Rejected::Partial { seen, expected } => {
                write!(f, "partial board ({seen} of {expected} corners seen)")
            }
            Rejected::Blurred { blur, limit } => {
                write!(f, "blurred (σ {blur:.1} px, limit {limit:.1})")
            }
        }
    }
}

/// A float image with borders clamped.
struct Plane {
    w: usize,
    h: usize,
    v: Vec<f32>,
}

impl Plane {
    fn at(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.w as isize - 1) as usize;
        let y = y.clamp(0, self.h as isize - 1) as usize;
        self.v[y * self.w + x]
    }
    fn bilinear(&self, x: f64, y: f64) -> f64 {
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as isize, y0 as isize);
        let a = f64::from(self.at(x0, y0)) * (1.0 - fx) + f64::from(self.at(x0 + 1, y0)) * fx;
        let b =
            f64::from(self.at(x0, y0 + 1)) * (1.0 - fx) + f64::from(self.at(x0 + 1, y0 + 1)) * fx;
        a * (1.0 - fy) + b * fy
    }
}

/// A separable Gaussian blur of standard deviation `sigma`.
fn blur(img: &GrayImage, sigma: f64) -> Plane {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let r = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    let src = Plane {
        w,
        h,
        v: img.as_raw().iter().map(|&p| f32::from(p)).collect(),
    };
    // One separable pass along (dx, dy).
    let pass = |from: &Plane, dx: isize, dy: isize| -> Plane {
        let mut out = Plane {
            w,
            h,
            v: vec![0.0; w * h],
        };
        for y in 0..h {
            for x in 0..w {
                out.v[y * w + x] = kernel
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let o = k as isize - r;
                        c * from.at(x as isize + o * dx, y as isize + o * dy)
                    })
                    .sum();
            }
        }
        out
    };
    pass(&pass(&src, 1, 0), 0, 1)
}

/// Finds `board` in `image`.
pub fn detect_board(
    image: &GrayImage,
    board: &Board,
    options: &DetectOptions,
) -> Result<Detection, Rejected> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let margin = (options.ring_radius.ceil() as usize + 3).max(4);
    if w <= 2 * margin + 2 || h <= 2 * margin + 2 {
        return Err(Rejected::NotFound);
    }
    let smooth = blur(image, 1.5);
    let fine = blur(image, 1.0);
    // Saddle strength: −det(Hessian) where it is positive.
    let mut strength = vec![0.0f32; w * h];
    let mut max = 0.0f32;
    for y in margin..h - margin {
        for x in margin..w - margin {
            let (xi, yi) = (x as isize, y as isize);
            let c = smooth.at(xi, yi);
            let dxx = smooth.at(xi + 1, yi) - 2.0 * c + smooth.at(xi - 1, yi);
            let dyy = smooth.at(xi, yi + 1) - 2.0 * c + smooth.at(xi, yi - 1);
            let dxy = 0.25
                * (smooth.at(xi + 1, yi + 1)
                    - smooth.at(xi + 1, yi - 1)
                    - smooth.at(xi - 1, yi + 1)
                    + smooth.at(xi - 1, yi - 1));
            let s = dxy * dxy - dxx * dyy;
            if s > 0.0 {
                strength[y * w + x] = s;
                max = max.max(s);
            }
        }
    }
    if max <= 0.0 {
        return Err(Rejected::NotFound);
    }
    let threshold = options.min_relative_strength as f32 * max;
    let mut candidates: Vec<(f32, Point2<f64>)> = Vec::new();
    let nms = 3isize;
    for y in margin..h - margin {
        'pixel: for x in margin..w - margin {
            let s = strength[y * w + x];
            if s < threshold {
                continue;
            }
            for dy in -nms..=nms {
                for dx in -nms..=nms {
                    let (xx, yy) = ((x as isize + dx) as usize, (y as isize + dy) as usize);
                    let o = strength[yy * w + xx];
                    if o > s || (o == s && (dy, dx) < (0, 0)) {
                        continue 'pixel;
                    }
                }
            }
            let p = Point2::new(x as f64, y as f64);
            if is_x_junction(&smooth, &p, options.ring_radius) {
                candidates.push((s, p));
            }
        }
    }
    // Subpixel refinement; duplicates merged (the stronger kept).
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut refined: Vec<Point2<f64>> = Vec::new();
    for (_, p) in &candidates {
        let Some(q) = refine_corner(&fine, p, 5) else {
            continue;
        };
        if q.x < 1.0 || q.y < 1.0 || q.x > (w - 2) as f64 || q.y > (h - 2) as f64 {
            continue;
        }
        if refined.iter().all(|r| (r - q).norm() > 3.0) {
            refined.push(q);
        }
    }
    let expected = board.len();
    let Some(order) = order_grid(&refined, board.cols, board.rows) else {
        return Err(if refined.len() >= expected / 2 && refined.len() >= 4 {
            Rejected::Partial {
                seen: refined.len().min(expected),
                expected,
            }
        } else {
            Rejected::NotFound
        });
    };
    let corners: Vec<Point2<f64>> = order.iter().map(|&i| refined[i]).collect();
    let mut blurs: Vec<f64> = corners.iter().filter_map(|c| edge_blur(&fine, c)).collect();
    blurs.sort_by(f64::total_cmp);
    let blur = blurs.get(blurs.len() / 2).copied().unwrap_or(0.0);
    if blur > options.max_blur {
        return Err(Rejected::Blurred {
            blur,
            limit: options.max_blur,
        });
    }
    Ok(Detection { corners, blur })
}

/// Whether the ring of radius `r` around `p` alternates dark, bright, dark, bright.
fn is_x_junction(img: &Plane, p: &Point2<f64>, r: f64) -> bool {
    const N: usize = 24;
    let ring: Vec<f64> = (0..N)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / N as f64;
            img.bilinear(p.x + r * a.cos(), p.y + r * a.sin())
        })
        .collect();
    let (lo, hi) = ring
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    if hi - lo < 12.0 {
        return false;
    }
    let mid = 0.5 * (lo + hi);
    let changes = (0..N)
        .filter(|&k| (ring[k] > mid) != (ring[(k + 1) % N] > mid))
        .count();
    // Opposite sectors alike: an X-junction is symmetric under a half turn.
    let symmetric = (0..N / 2)
        .filter(|&k| (ring[k] > mid) == (ring[k + N / 2] > mid))
        .count();
    changes == 4 && symmetric >= N / 2 - 2
}

/// The point `q` where every gradient in the window is orthogonal to `p − q`:
/// `Σ g gᵀ q = Σ g gᵀ p`, iterated on a window re-centred at each estimate.
fn refine_corner(img: &Plane, start: &Point2<f64>, radius: isize) -> Option<Point2<f64>> {
    let mut q = *start;
    let sigma_w = radius as f64 / 1.5;
    for _ in 0..20 {
        let mut a = Matrix2::<f64>::zeros();
        let mut b = Vector2::<f64>::zeros();
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                let (x, y) = (q.x + dx as f64, q.y + dy as f64);
                let gx = 0.5 * (img.bilinear(x + 1.0, y) - img.bilinear(x - 1.0, y));
                let gy = 0.5 * (img.bilinear(x, y + 1.0) - img.bilinear(x, y - 1.0));
                let wgt = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma_w * sigma_w)).exp();
                let g = Vector2::new(gx, gy);
                let ggt = g * g.transpose() * wgt;
                a += ggt;
                b += ggt * Vector2::new(x, y);
            }
        }
        if a.determinant().abs() < 1e-9 {
            return None;
        }
        let next = Point2::from(a.try_inverse()? * b);
        let shift = (next - q).norm();
        q = next;
        if (q - start).norm() > 3.0 {
            return None;
        }
        if shift < 1e-3 {
            break;
        }
    }
    Some(q)
}

/// The blur at a corner, as the σ of a Gaussian: a step of contrast `c` blurred by σ has a
/// steepest gradient of `c / (σ √(2π))`; the 1-pixel smoothing of `img` is taken out.
fn edge_blur(img: &Plane, p: &Point2<f64>) -> Option<f64> {
    let (mut lo, mut hi, mut steepest) = (f64::MAX, f64::MIN, 0.0f64);
    for dy in -6..=6 {
        for dx in -6..=6 {
            let (x, y) = (p.x + f64::from(dx), p.y + f64::from(dy));
            let v = img.bilinear(x, y);
            lo = lo.min(v);
            hi = hi.max(v);
            if dx * dx + dy * dy <= 16 {
                let gx = 0.5 * (img.bilinear(x + 1.0, y) - img.bilinear(x - 1.0, y));
                let gy = 0.5 * (img.bilinear(x, y + 1.0) - img.bilinear(x, y - 1.0));
                steepest = steepest.max((gx * gx + gy * gy).sqrt());
            }
        }
    }
    if steepest <= 0.0 {
        return None;
    }
    let sigma = (hi - lo) / (steepest * (std::f64::consts::TAU).sqrt());
    Some((sigma * sigma - 1.0).max(0.0).sqrt())
}
