//! Binary descriptors at corners: upright BRIEF ("BRIEF: Binary Robust Independent Elementary
//! Features", Calonder, Lepetit, Strecha and Fua, ECCV 2010).
//!
//! A descriptor is 256 intensity comparisons `I(p + a) < I(p + b)` in a 31x31 patch of a
//! smoothed image, the pairs drawn once from an isotropic Gaussian of σ = 31/5 (the paper's
//! sampling G II, its best). It is not rotated to the patch's orientation: a camera on a car
//! or a robot barely rolls, and the upright test tells more places apart than a rotated one.
//! The pattern comes from a fixed seed with integer arithmetic only, so it is the same on
//! every platform.

use image::GrayImage;

/// Half the side of the patch the pairs are drawn in.
pub const PATCH_RADIUS: i32 = 15;

/// 256 bits: a descriptor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Descriptor(pub [u64; 4]);

impl Descriptor {
    /// The number of bits where `self` and `other` differ.
    #[inline]
    pub fn hamming(&self, other: &Descriptor) -> u32 {
        self.0
            .iter()
            .zip(&other.0)
            .map(|(a, b)| (a ^ b).count_ones())
            .sum()
    }

    /// Bits `16 k .. 16 k + 16`, for `k` in `0..16`: the substrings a multi-index hash keys on.
    #[inline]
    pub fn chunk(&self, k: usize) -> u16 {
        (self.0[k / 4] >> (16 * (k % 4))) as u16
    }
}

/// The 256 point pairs of the test, offsets from the corner in pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BriefPattern {
    pairs: Vec<[(i8, i8); 2]>,
}

impl Default for BriefPattern {
    fn default() -> Self {
        Self::standard()
    }
}

impl BriefPattern {
    /// monocle's pattern: 256 pairs from seed 0x6d6f6e6f636c65 ("monocle").
    pub fn standard() -> Self {
        let mut state = 0x006d_6f6e_6f63_6c65_u64;
        let mut coordinate = || gaussian_offset(&mut state);
        let pairs = (0..256)
            .map(|_| {
                let a = (coordinate(), coordinate());
                let mut b = (coordinate(), coordinate());
                while b == a {
                    b = (coordinate(), coordinate());
                }
                [a, b]
            })
            .collect();
        Self { pairs }
    }

    /// The pairs.
    pub fn pairs(&self) -> &[[(i8, i8); 2]] {
        &self.pairs
    }
}

/// SplitMix64: the next 64 random bits of `state`.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// An offset from a Gaussian of σ = 31/5 px, rounded and clamped to the patch. The Gaussian is
/// the sum of twelve 16-bit uniforms (variance 12 × (2¹⁶)²/12), in integers.
fn gaussian_offset(state: &mut u64) -> i8 {
    let sum: i64 = (0..3)
        .map(|_| {
            let r = splitmix64(state);
            (0..4)
                .map(|k| ((r >> (16 * k)) & 0xffff) as i64)
                .sum::<i64>()
        })
        .sum();
    // Centred: mean 12 × 32767.5; the standard deviation of the sum is 65536 (one unit).
    let centred = 2 * sum - 12 * 65535;
    // offset = centred / (2 × 65536) × σ, σ = 31/5, rounded half away from zero.
    let scaled = centred * 31;
    let denominator = 2 * 65536 * 5;
    let rounded = (scaled + scaled.signum() * denominator / 2) / denominator;
    rounded.clamp(-(PATCH_RADIUS as i64), PATCH_RADIUS as i64) as i8
}

/// The descriptor of every point of `points` (pixels) in `smoothed` (an image already smoothed,
/// as BRIEF's test needs: σ ≈ 2 px), into `out` (one entry per point, `None` where the patch
/// leaves the image). The point is rounded to the nearest pixel.
pub fn describe_into(
    smoothed: &GrayImage,
    points: &[(f32, f32)],
    pattern: &BriefPattern,
    out: &mut Vec<Option<Descriptor>>,
) {
    let (w, h) = (smoothed.width() as i64, smoothed.height() as i64);
    let data = smoothed.as_raw();
    out.clear();
    out.extend(points.iter().map(|&(x, y)| {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let r = PATCH_RADIUS as i64;
        if cx < r || cy < r || cx + r >= w || cy + r >= h {
            return None;
        }
        let at = |(dx, dy): (i8, i8)| data[((cy + dy as i64) * w + cx + dx as i64) as usize];
        let mut bits = [0u64; 4];
        for (i, [a, b]) in pattern.pairs.iter().enumerate() {
            bits[i / 64] |= u64::from(at(*a) < at(*b)) << (i % 64);
        }
        Some(Descriptor(bits))
    }));
}

/// [`describe_into`] into a new vector.
pub fn describe(
    smoothed: &GrayImage,
    points: &[(f32, f32)],
    pattern: &BriefPattern,
) -> Vec<Option<Descriptor>> {
    let mut out = Vec::with_capacity(points.len());
    describe_into(smoothed, points, pattern, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn textured(w: u32, h: u32, seed: u64) -> GrayImage {
        let mut state = seed;
        let noise: Vec<u8> = (0..w * h).map(|_| splitmix64(&mut state) as u8).collect();
        let raw = GrayImage::from_raw(w, h, noise).unwrap();
        crate::smooth::gaussian_blur(&raw, 2.0)
    }

    #[test]
    fn the_pattern_is_fixed_gaussian_and_inside_the_patch() {
        let p = BriefPattern::standard();
        assert_eq!(p, BriefPattern::standard());
        assert_eq!(p.pairs().len(), 256);
        let coords: Vec<f64> = p
            .pairs()
            .iter()
            .flat_map(|[a, b]| [a.0, a.1, b.0, b.1])
            .map(f64::from)
            .collect();
        assert!(coords.iter().all(|c| c.abs() <= PATCH_RADIUS as f64));
        let mean = coords.iter().sum::<f64>() / coords.len() as f64;
        let sd =
            (coords.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / coords.len() as f64).sqrt();
        assert!(mean.abs() < 0.6, "{mean}");
        assert!((sd - 6.2).abs() < 0.6, "{sd}");
        assert!(p.pairs().iter().all(|[a, b]| a != b));
    }

    #[test]
    fn a_point_is_described_alike_in_a_shifted_image_and_apart_from_others() {
        let img = textured(200, 120, 7);
        // The same content shifted by (3, 2) pixels.
        let shifted = GrayImage::from_fn(200, 120, |x, y| {
            *img.get_pixel(x.saturating_sub(3), y.saturating_sub(2))
        });
        let pattern = BriefPattern::standard();
        let here = describe(&img, &[(60.0, 50.0), (120.0, 70.0)], &pattern);
        let there = describe(&shifted, &[(63.0, 52.0)], &pattern);
        let (a, b, c) = (here[0].unwrap(), here[1].unwrap(), there[0].unwrap());
        assert_eq!(a.hamming(&c), 0);
        // Unrelated patches differ in about half of the bits.
        assert!((80..=176).contains(&a.hamming(&b)), "{}", a.hamming(&b));
    }

    #[test]
    fn points_whose_patch_leaves_the_image_have_no_descriptor() {
        let img = textured(64, 48, 1);
        let pattern = BriefPattern::standard();
        let d = describe(
            &img,
            &[
                (15.0, 15.0),
                (14.4, 20.0),
                (48.0, 32.0),
                (48.6, 20.0),
                (f32::NAN, 3.0),
            ],
            &pattern,
        );
        let has: Vec<bool> = d.iter().map(Option::is_some).collect();
        assert_eq!(has, [true, false, true, false, false]);
    }

    #[test]
    fn chunks_cover_the_bits_in_order() {
        let d = Descriptor([0x0123_4567_89ab_cdef, 1, 0, u64::MAX]);
        assert_eq!(d.chunk(0), 0xcdef);
        assert_eq!(d.chunk(3), 0x0123);
        assert_eq!(d.chunk(4), 1);
        assert_eq!(d.chunk(15), 0xffff);
    }

    proptest! {
        /// Any point, finite or not, inside or far outside, gives an answer and no panic;
        /// the Hamming distance is a metric's: symmetric and zero on itself.
        #[test]
        fn any_point_is_answered(x in -1e6f32..1e6, y in -1e6f32..1e6, seed in 0u64..4) {
            let img = textured(40, 40, seed);
            let pattern = BriefPattern::standard();
            let d = describe(&img, &[(x, y), (20.0, 20.0)], &pattern);
            prop_assert_eq!(d.len(), 2);
            let centre = d[1].unwrap();
            if let Some(a) = d[0] {
                prop_assert_eq!(a.hamming(&centre), centre.hamming(&a));
                prop_assert_eq!(a.hamming(&a), 0);
            }
        }
    }
}
