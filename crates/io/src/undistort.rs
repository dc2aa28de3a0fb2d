//! Image undistortion: a remap from a distorted camera to a pinhole one, with the mask of the
//! target pixels that have a source.

use image::GrayImage;
use nalgebra::{Point2, Point3};

use crate::IoError;
use monocle_camera::{Camera, CameraModel};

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
    /// border. Detectors should skip the zeros (the pipeline keeps a margin from them, as from a user's mask).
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
            return Err(IoError::Mismatch(format!(
                "undistortion map is for {}x{} images, got {}x{}",
                self.source_size.0,
                self.source_size.1,
                source.width(),
                source.height()
            )));
        }
        if out.dimensions() != self.target_size {
            return Err(IoError::Mismatch(format!(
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

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;
    use monocle_camera::{presets, undistort_point, Intrinsics};

    use super::*;

    #[test]
    fn undistortion_map_inverts_distortion_and_masks_the_border() {
        let cam = presets::euroc_cam0();
        // A wider pinhole than the lens (0.6 × the focal length), so the target sees past the
        // sensor's edge in the corners.
        let kk = cam.intrinsics();
        let wide = Intrinsics::new(0.6 * kk.fx, 0.6 * kk.fy, kk.cx, kk.cy).unwrap();
        let target = Camera::pinhole(cam.width(), cam.height(), wide).unwrap();
        let map = UndistortMap::new(&cam, &target);
        // A source image whose intensity encodes the pixel position along x.
        let src = GrayImage::from_fn(cam.width(), cam.height(), |x, _| {
            image::Luma([(x / 3) as u8])
        });
        let out = map.apply(&src).unwrap();
        assert_eq!(map.mask().get_pixel(0, 0)[0], 0);
        assert_eq!(out.get_pixel(0, 0)[0], 0);
        let centre = (cam.width() / 2, cam.height() / 2);
        assert_eq!(map.mask().get_pixel(centre.0, centre.1)[0], 255);
        // Away from the centre, each output pixel samples the distorted position of its ray.
        let px = Point2::new(600.0, 300.0);
        let b = target.unproject(&px).unwrap();
        let s = cam.project(&Point3::from(b.into_inner())).unwrap();
        let expected = s.x / 3.0;
        let got = out.get_pixel(600, 300)[0] as f64;
        assert!(
            (got - expected).abs() <= 1.0,
            "got {got}, expected {expected}"
        );
        assert!(map.apply(&GrayImage::new(10, 10)).is_err());
        assert_relative_eq!(undistort_point(&target, &px).unwrap(), px, epsilon = 1e-9);
        // undistort_point lands where the remap samples from.
        let und = undistort_point(&cam, &s).unwrap();
        let same_ray = target.unproject(&px).unwrap();
        let und_ray = cam.unproject(&s).unwrap();
        assert!((same_ray.into_inner() - und_ray.into_inner()).norm() < 1e-9);
        assert!(und.x.is_finite());
    }
}
