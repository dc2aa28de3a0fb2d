//! Gaussian smoothing of an 8-bit image: the derivative scale of the corner response.
//!
//! A corner response from 3x3 gradients of the raw image measures structure at the scale of a
//! pixel, where rendering aliases, sensor noise and compression blocks live. Smoothing first
//! with a Gaussian of σ_D measures it at the scale σ_D ("Scale & Affine Invariant Interest
//! Point Detectors", Mikolajczyk and Schmid, 2004: the derivative scale of the
//! scale-adapted Harris detector), which selects corners of the scene's structures, the ones
//! a tracker follows over many frames.

use image::GrayImage;
use rayon::prelude::*;

/// Rows per rayon task.
const ROWS_PER_TASK: usize = 16;

/// The largest σ accepted (pixels): its kernel spans 61 pixels.
pub const MAX_SIGMA: f32 = 10.0;

/// Normalised taps of a Gaussian of `sigma` truncated at ⌈3σ⌉.
pub fn gaussian_taps(sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as i32;
    let taps: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = taps.iter().sum();
    taps.into_iter().map(|t| t / sum).collect()
}

/// Reusable buffers of [`gaussian_blur_into`].
#[derive(Debug, Default, Clone)]
pub struct SmoothWorkspace {
    /// The horizontally smoothed image, in f32.
    rows: Vec<f32>,
}

/// `img` smoothed by a separable Gaussian of `sigma` pixels (borders replicated), rounded
/// to 8 bits.
///
/// A `sigma` above [`MAX_SIGMA`] smooths at `MAX_SIGMA`; zero, a negative one or NaN copies
/// the image (the detector refuses those before they get here). Each output pixel is summed
/// tap by tap in the kernel's order, so the result does not depend on the number of threads.
pub fn gaussian_blur_into(
    img: &GrayImage,
    sigma: f32,
    ws: &mut SmoothWorkspace,
    out: &mut GrayImage,
) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if out.dimensions() != img.dimensions() {
        *out = GrayImage::new(img.width(), img.height());
    }
    if !(sigma > 0.0) {
        out.as_mut().copy_from_slice(img.as_raw());
        return;
    }
    let sigma = sigma.min(MAX_SIGMA);
    if w == 0 || h == 0 {
        return;
    }
    let taps = gaussian_taps(sigma);
    let r = taps.len() / 2;
    ws.rows.clear();
    ws.rows.resize(w * h, 0.0);
    let src = img.as_raw();
    // Horizontal pass: each row with r replicated pixels on either side, then one shifted
    // multiply-add per tap over the whole row.
    ws.rows
        .par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .with_min_len(ROWS_PER_TASK)
        .for_each_init(
            || vec![0f32; w + 2 * r],
            |padded, (dst, row)| {
                let (first, last) = (row[0] as f32, row[w - 1] as f32);
                padded[..r].fill(first);
                for (p, &v) in padded[r..r + w].iter_mut().zip(row) {
                    *p = v as f32;
                }
                padded[r + w..].fill(last);
                dst.fill(0.0);
                for (k, &t) in taps.iter().enumerate() {
                    for (d, s) in dst.iter_mut().zip(&padded[k..k + w]) {
                        *d += t * s;
                    }
                }
            },
        );
    // Vertical pass: rows beyond the image replicate its first and last.
    let rows = &ws.rows;
    out.as_mut()
        .par_chunks_mut(w)
        .enumerate()
        .with_min_len(ROWS_PER_TASK)
        .for_each_init(
            || vec![0f32; w],
            |acc, (y, dst)| {
                acc.fill(0.0);
                for (k, &t) in taps.iter().enumerate() {
                    let yy = (y + k).saturating_sub(r).min(h - 1);
                    for (a, s) in acc.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                        *a += t * s;
                    }
                }
                for (d, a) in dst.iter_mut().zip(acc.iter()) {
                    *d = a.round().clamp(0.0, 255.0) as u8;
                }
            },
        );
}

/// [`gaussian_blur_into`] into a new image.
pub fn gaussian_blur(img: &GrayImage, sigma: f32) -> GrayImage {
    let mut out = GrayImage::new(img.width(), img.height());
    gaussian_blur_into(img, sigma, &mut SmoothWorkspace::default(), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_image_stays_flat_and_the_taps_sum_to_one() {
        for sigma in [0.5, 1.0, 1.7, 4.0] {
            let taps = gaussian_taps(sigma);
            assert!((taps.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            assert_eq!(taps.len() % 2, 1);
            let img = GrayImage::from_pixel(37, 23, image::Luma([173]));
            let out = gaussian_blur(&img, sigma);
            assert!(out.pixels().all(|p| p.0[0] == 173), "sigma {sigma}");
        }
    }

    #[test]
    fn a_step_is_smoothed_into_a_symmetric_ramp() {
        // A vertical step from 0 to 200 between columns 19 and 20.
        let img = GrayImage::from_fn(40, 9, |x, _| image::Luma([if x < 20 { 0 } else { 200 }]));
        let out = gaussian_blur(&img, 1.5);
        for y in 0..9 {
            let row: Vec<u8> = (0..40).map(|x| out.get_pixel(x, y).0[0]).collect();
            assert!(row.windows(2).all(|p| p[0] <= p[1]), "monotone: {row:?}");
            // Symmetric about the step: v(19 − i) + v(20 + i) = 200, to rounding.
            for i in 0..20 {
                let s = row[19 - i] as i32 + row[20 + i] as i32;
                assert!((s - 200).abs() <= 1, "column pair {i}: {row:?}");
            }
            assert!(row[19] > 40 && row[19] < 100, "the step is spread: {row:?}");
            assert_eq!((row[0], row[39]), (0, 200), "far from the step, unchanged");
        }
    }

    #[test]
    fn smoothing_removes_pixel_scale_noise_and_keeps_the_mean() {
        // A checkerboard of single pixels (the highest frequency) vanishes to its mean.
        let img = GrayImage::from_fn(32, 32, |x, y| {
            image::Luma([if (x + y) % 2 == 0 { 60 } else { 140 }])
        });
        let out = gaussian_blur(&img, 1.5);
        for y in 6..26 {
            for x in 6..26 {
                let v = out.get_pixel(x, y).0[0] as i32;
                assert!((v - 100).abs() <= 1, "({x}, {y}) = {v}");
            }
        }
    }

    #[test]
    fn no_sigma_copies_and_a_huge_one_is_bounded() {
        let img = GrayImage::from_fn(9, 7, |x, y| image::Luma([(x * 20 + y) as u8]));
        for sigma in [0.0, -1.0, f32::NAN] {
            assert_eq!(gaussian_blur(&img, sigma), img, "sigma {sigma}");
        }
        let flat = GrayImage::from_pixel(5, 5, image::Luma([77]));
        assert_eq!(gaussian_blur(&flat, 1e30), flat);
    }

    #[test]
    fn a_one_pixel_image_is_its_own_smoothing() {
        let img = GrayImage::from_pixel(1, 1, image::Luma([9]));
        assert_eq!(gaussian_blur(&img, 2.0).get_pixel(0, 0).0[0], 9);
    }
}
