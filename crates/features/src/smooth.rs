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

/// Whether `sigma` is a smoothing the detector accepts: finite, in [0, [`MAX_SIGMA`]] (0 is
/// none).
pub fn is_valid_sigma(sigma: f32) -> bool {
    sigma.is_finite() && (0.0..=MAX_SIGMA).contains(&sigma)
}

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
    // Every value is written below: no need to clear what a frame of the same size left.
    ws.rows.resize(w * h, 0.0);
    let src = img.as_raw();
    // Horizontal pass: each row with r replicated pixels on either side, then the taps over
    // its shifted copies.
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
                dispatch_convolve(&taps, |k| &padded[k..k + w], dst);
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
                let row = |k: usize| {
                    let yy = (y + k).saturating_sub(r).min(h - 1);
                    &rows[yy * w..(yy + 1) * w]
                };
                dispatch_convolve(&taps, row, acc);
                for (d, a) in dst.iter_mut().zip(acc.iter()) {
                    *d = round_to_u8(*a);
                }
            },
        );
}

/// Output pixels per block of [`convolve`], held in registers across the taps.
const BLOCK: usize = 16;

/// [`convolve`] compiled for the widest SIMD the CPU has (pulp's run-time dispatch); every
/// width gives the same bits, since each pixel's sum is formed in the same order.
fn dispatch_convolve<'a, F: Fn(usize) -> &'a [f32]>(taps: &[f32], source: F, out: &mut [f32]) {
    pulp::Arch::new().dispatch(Convolve { taps, source, out });
}

/// [`convolve`]'s arguments, for pulp to inline its body into a function compiled for the
/// CPU's SIMD.
struct Convolve<'o, 't, F> {
    taps: &'t [f32],
    source: F,
    out: &'o mut [f32],
}

impl<'a, F: Fn(usize) -> &'a [f32]> pulp::WithSimd for Convolve<'_, '_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        convolve(self.taps, self.source, self.out);
    }
}

/// `out[i] = Σ_k taps[k] · source(k)[i]`, summed tap after tap from 0 in the kernel's order
/// (so every pixel's sum is the same whatever the block), `BLOCK` pixels at a time: the
/// partial sums stay in registers instead of going through memory once per tap.
#[inline(always)]
fn convolve<'a>(taps: &[f32], source: impl Fn(usize) -> &'a [f32], out: &mut [f32]) {
    let n = out.len();
    let blocks = n - n % BLOCK;
    for (b, o) in out[..blocks].chunks_exact_mut(BLOCK).enumerate() {
        let x = b * BLOCK;
        let mut acc = [0f32; BLOCK];
        for (k, &t) in taps.iter().enumerate() {
            let s = &source(k)[x..x + BLOCK];
            for (a, v) in acc.iter_mut().zip(s) {
                *a += t * v;
            }
        }
        o.copy_from_slice(&acc);
    }
    for (i, o) in out[blocks..].iter_mut().enumerate() {
        let mut a = 0.0;
        for (k, &t) in taps.iter().enumerate() {
            a += t * source(k)[blocks + i];
        }
        *o = a;
    }
}

/// `a.round().clamp(0.0, 255.0) as u8` for a ≥ 0, in a form that vectorises (`f32::round`
/// is a library call on the baseline x86-64): adding the float just below ½ and truncating
/// rounds halves away from zero exactly, as LLVM itself expands `round` where it can; the
/// cast saturates at 255.
#[inline(always)]
fn round_to_u8(a: f32) -> u8 {
    const JUST_BELOW_HALF: f32 = 0.5 - f32::EPSILON / 4.0;
    (a + JUST_BELOW_HALF) as u8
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
    fn the_rounding_is_round_half_away_clamped() {
        // Every float of [0, 256) whose fraction is near a half or a whole, and a sweep.
        let mut checked = 0;
        for i in 0..256u32 {
            for base in [i as f32, i as f32 + 0.5] {
                let mut up = base;
                let mut down = base;
                for _ in 0..64 {
                    for a in [up, down] {
                        if a >= 0.0 {
                            assert_eq!(round_to_u8(a), a.round().clamp(0.0, 255.0) as u8, "{a}");
                            checked += 1;
                        }
                    }
                    up = f32::from_bits(up.to_bits() + 1);
                    down = f32::from_bits(down.to_bits().saturating_sub(1));
                }
            }
        }
        for k in 0..1_000_000u32 {
            let a = k as f32 * 2.56e-4;
            assert_eq!(round_to_u8(a), a.round().clamp(0.0, 255.0) as u8, "{a}");
        }
        assert!(checked > 60_000);
        assert_eq!(round_to_u8(300.0), 255);
    }

    #[test]
    fn a_one_pixel_image_is_its_own_smoothing() {
        let img = GrayImage::from_pixel(1, 1, image::Luma([9]));
        assert_eq!(gaussian_blur(&img, 2.0).get_pixel(0, 0).0[0], 9);
    }
}
