use image::GrayImage;
use nalgebra::{Point2, Point3};

use super::{Camera, CameraModel};
use crate::IoError;

/// The pixel of a distorted camera as seen by its ideal pinhole counterpart (same intrinsics):
/// unproject through the model, project with `K`. `None` outside the model's domain or behind
/// the image plane. Converges to better than 1e-9 px.
pub fn undistort_point(camera: &Camera, pixel: &Point2<f64>) -> Option<Point2<f64>> {
    let b = camera.unproject(pixel)?;
    if b.z <= 0.0 {
        return None;
    }
    let k = camera.intrinsics();
    Some(Point2::new(
        k.fx * b.x / b.z + k.cx,
        k.fy * b.y / b.z + k.cy,
    ))
}

/// A remap from a distorted source camera to a target camera (typically the pinhole with the
/// same intrinsics), built once and applied to every frame with bilinear interpolation.
#[derive(Debug, Clone)]
pub struct UndistortMap {
    source_size: (u32, u32),
    target_size: (u32, u32),
    /// Source pixel for each target pixel, row-major; NaN where the target pixel has none.
    map: Vec<[f32; 2]>,
    mask: GrayImage,
}

impl UndistortMap {
    /// Builds the remap `target pixel → source pixel`.
    pub fn new(source: &Camera, target: &Camera) -> Self {
        let (tw, th) = (target.width(), target.height());
        let (sw, sh) = (source.width() as f32, source.height() as f32);
        let mut map = Vec::with_capacity(tw as usize * th as usize);
        let mut mask = GrayImage::new(tw, th);
        for v in 0..th {
            for u in 0..tw {
                let src = target
                    .unproject(&Point2::new(u as f64, v as f64))
                    .and_then(|b| source.project(&Point3::from(b.into_inner())));
                let entry = match src {
                    Some(s)
                        if s.x >= 0.0
                            && s.y >= 0.0
                            && (s.x as f32) <= sw - 1.0
                            && (s.y as f32) <= sh - 1.0 =>
                    {
                        mask.put_pixel(u, v, image::Luma([255]));
                        [s.x as f32, s.y as f32]
                    }
                    _ => [f32::NAN, f32::NAN],
                };
                map.push(entry);
            }
        }
        Self {
            source_size: (source.width(), source.height()),
            target_size: (tw, th),
            map,
            mask,
        }
    }

    /// The valid region of the target image: 255 where a source pixel exists, 0 in the black
    /// border. Detectors should skip the zeros (see [`erode_mask`] for a safety margin).
    pub fn mask(&self) -> &GrayImage {
        &self.mask
    }

    /// Undistorts `source` into a new image.
    pub fn apply(&self, source: &GrayImage) -> Result<GrayImage, IoError> {
        let mut out = GrayImage::new(self.target_size.0, self.target_size.1);
        self.apply_into(source, &mut out)?;
        Ok(out)
    }

    /// Undistorts `source` into `out` (which must have the target size), allocating nothing.
    pub fn apply_into(&self, source: &GrayImage, out: &mut GrayImage) -> Result<(), IoError> {
        if source.dimensions() != self.source_size {
            return Err(IoError::InvalidCamera(format!(
                "undistortion map is for {}x{} images, got {}x{}",
                self.source_size.0,
                self.source_size.1,
                source.width(),
                source.height()
            )));
        }
        if out.dimensions() != self.target_size {
            return Err(IoError::InvalidCamera(format!(
                "undistortion output must be {}x{}, got {}x{}",
                self.target_size.0,
                self.target_size.1,
                out.width(),
                out.height()
            )));
        }
        let sw = self.source_size.0 as usize;
        let src = source.as_raw();
        for (dst, &[x, y]) in out.iter_mut().zip(&self.map) {
            if x.is_nan() {
                *dst = 0;
                continue;
            }
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (x1, y1) = (
                (x0 + 1).min(sw - 1),
                (y0 + 1).min(self.source_size.1 as usize - 1),
            );
            let (ax, ay) = (x - x0 as f32, y - y0 as f32);
            let p = |xx: usize, yy: usize| src[yy * sw + xx] as f32;
            let top = p(x0, y0) + ax * (p(x1, y0) - p(x0, y0));
            let bottom = p(x0, y1) + ax * (p(x1, y1) - p(x0, y1));
            *dst = (top + ay * (bottom - top)).round().clamp(0.0, 255.0) as u8;
        }
        Ok(())
    }
}

/// Shrinks the valid (non-zero) region of a mask by `radius` pixels (a square min filter), so
/// that a detector's window around a kept pixel lies wholly inside the valid region.
pub fn erode_mask(mask: &GrayImage, radius: u32) -> GrayImage {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let r = radius as usize;
    let src = mask.as_raw();
    let mut horizontal = vec![0u8; w * h];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        for x in 0..w {
            let lo = x.saturating_sub(r);
            let hi = (x + r).min(w - 1);
            let inside = x >= r && x + r < w;
            horizontal[y * w + x] = if inside && row[lo..=hi].iter().all(|&v| v != 0) {
                255
            } else {
                0
            };
        }
    }
    let mut out = GrayImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let inside = y >= r && y + r < h;
            let ok = inside && (y - r..=y + r).all(|yy| horizontal[yy * w + x] != 0);
            out.put_pixel(x as u32, y as u32, image::Luma([if ok { 255 } else { 0 }]));
        }
    }
    out
}
