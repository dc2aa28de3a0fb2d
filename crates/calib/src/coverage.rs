//! Where the corners of the kept views fell: a grid of cells over the image.

use image::{Rgb, RgbImage};
use nalgebra::Point2;

/// A coverage map: corner counts on a `cells_x` x `cells_y` grid over a `width` x `height` image.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    width: u32,
    height: u32,
    cells_x: usize,
    cells_y: usize,
    counts: Vec<usize>,
    points: Vec<Point2<f64>>,
}

impl Coverage {
    /// The coverage of `views` over an image of `size`, on an 8x6 grid.
    pub fn new(size: (u32, u32), views: &[&[Point2<f64>]]) -> Coverage {
        let (cells_x, cells_y) = (8, 6);
        let mut counts = vec![0; cells_x * cells_y];
        let mut points = Vec::new();
        for p in views.iter().flat_map(|v| v.iter()) {
            let cx = ((p.x / size.0 as f64) * cells_x as f64).floor();
            let cy = ((p.y / size.1 as f64) * cells_y as f64).floor();
            if cx >= 0.0 && cy >= 0.0 && (cx as usize) < cells_x && (cy as usize) < cells_y {
                counts[cy as usize * cells_x + cx as usize] += 1;
                points.push(*p);
            }
        }
        Coverage {
            width: size.0,
            height: size.1,
            cells_x,
            cells_y,
            counts,
            points,
        }
    }

    /// The share of cells that hold a corner, 0..1.
    pub fn covered(&self) -> f64 {
        self.counts.iter().filter(|c| **c > 0).count() as f64 / self.counts.len() as f64
    }

    /// Which of the image's border cells (its outer ring, where distortion is strongest) hold no
    /// corner, named (`top-left`, `right`, …); empty when the whole border is covered.
    pub fn empty_regions(&self) -> Vec<&'static str> {
        let (nx, ny) = (self.cells_x, self.cells_y);
        let filled = |x0: usize, x1: usize, y0: usize, y1: usize| {
            (y0..y1).any(|y| (x0..x1).any(|x| self.counts[y * nx + x] > 0))
        };
        let (tx, ty) = (nx / 4, ny / 3);
        let mut empty = Vec::new();
        for (name, x0, x1, y0, y1) in [
            ("top-left", 0, tx, 0, ty),
            ("top", tx, nx - tx, 0, ty),
            ("top-right", nx - tx, nx, 0, ty),
            ("left", 0, tx, ty, ny - ty),
            ("right", nx - tx, nx, ty, ny - ty),
            ("bottom-left", 0, tx, ny - ty, ny),
            ("bottom", tx, nx - tx, ny - ty, ny),
            ("bottom-right", nx - tx, nx, ny - ty, ny),
        ] {
            if !filled(x0, x1, y0, y1) {
                empty.push(name);
            }
        }
        empty
    }

    /// An image of the map: empty cells red, covered ones green (brighter with more corners),
    /// every corner a white dot, at a quarter of the image's size (at least 160 wide).
    pub fn image(&self) -> RgbImage {
        let scale = (160.0 / self.width as f64).max(0.25);
        let (w, h) = (
            ((self.width as f64 * scale).round() as u32).max(1),
            ((self.height as f64 * scale).round() as u32).max(1),
        );
        let max = self.counts.iter().copied().max().unwrap_or(0).max(1) as f64;
        let mut img = RgbImage::from_fn(w, h, |x, y| {
            let cx = (x as usize * self.cells_x / w as usize).min(self.cells_x - 1);
            let cy = (y as usize * self.cells_y / h as usize).min(self.cells_y - 1);
            let n = self.counts[cy * self.cells_x + cx];
            if n == 0 {
                Rgb([120, 20, 20])
            } else {
                Rgb([20, (60.0 + 150.0 * n as f64 / max) as u8, 40])
            }
        });
        for p in &self.points {
            let (x, y) = ((p.x * scale) as u32, (p.y * scale) as u32);
            if x < w && y < h {
                img.put_pixel(x, y, Rgb([255, 255, 255]));
            }
        }
        img
    }
}
