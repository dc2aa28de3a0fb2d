use image::GrayImage;
use rayon::prelude::*;

/// Replicated border around every level, wider than the largest KLT half-window (25) plus
/// the bilinear neighbour: windows near the border read padding instead of clamping.
pub const PAD: usize = 28;

/// Rows per rayon task: fewer, larger tasks than one per row.
const ROWS_PER_TASK: usize = 32;

/// Rows per task for a plane of `pixels`: small planes run as one task, since waking the
/// other threads would cost more than their share of the work.
fn rows_per_task(pixels: usize) -> usize {
    if pixels < 150_000 {
        usize::MAX
    } else {
        ROWS_PER_TASK
    }
}

/// The σ, in level `level`'s pixels, of the Gaussian that brings that level to a blur of
/// `sigma` full-image pixels: each downsampling's [1 4 6 4 1]/16 has variance 1 in its
/// source's pixels, so level L is already blurred by (4^L − 1)/3 full-image pixels².
pub fn remaining_sigma(sigma: f32, level: usize) -> f32 {
    if level == 0 {
        return sigma;
    }
    let blurred = ((1u64 << (2 * level)) - 1) as f32 / 3.0;
    (sigma * sigma - blurred).max(0.0).sqrt() / (1u32 << level) as f32
}

/// One level of a [`Pyramid`]: the image as f32, stored with a replicated border of `PAD`
/// (28) pixels. (The tracker takes each template's gradients from the template itself.)
#[derive(Debug, Clone, Default)]
pub struct Level {
    /// Width (without the border).
    pub width: usize,
    /// Height (without the border).
    pub height: usize,
    /// Row stride of the padded planes: `width + 2 PAD`.
    pub stride: usize,
    /// Intensities, padded, row-major.
    pub image: Vec<f32>,
}

impl Level {
    /// Index in the padded planes of pixel (x, y) of the level (which may be in the border).
    #[inline]
    pub fn index(&self, x: isize, y: isize) -> usize {
        (y + PAD as isize) as usize * self.stride + (x + PAD as isize) as usize
    }

    /// The level as 8-bit grey (rounded), into `out` (resized only when its size changes).
    pub fn to_gray_into(&self, out: &mut GrayImage) {
        let (w, h) = (self.width, self.height);
        if (out.width() as usize, out.height() as usize) != (w, h) {
            *out = GrayImage::new(w as u32, h as u32);
        }
        let dst: &mut [u8] = out;
        for (y, row) in dst.chunks_exact_mut(w).enumerate() {
            let start = self.index(0, y as isize);
            for (d, &v) in row.iter_mut().zip(&self.image[start..start + w]) {
                *d = (v + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// The intensity at pixel (x, y), inside the level.
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.image[self.index(x as isize, y as isize)]
    }

    /// Sizes the plane; every value is overwritten by the build, so an unchanged size costs
    /// nothing (no re-zeroing per frame).
    fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.stride = width + 2 * PAD;
        let n = self.stride * (height + 2 * PAD);
        if self.image.len() != n {
            self.image.clear();
            self.image.resize(n, 0.0);
        }
    }
}

/// Fills the border of a padded plane by replicating the edge pixels.
fn replicate_border(plane: &mut [f32], width: usize, height: usize) {
    let stride = width + 2 * PAD;
    for y in PAD..PAD + height {
        let row = &mut plane[y * stride..(y + 1) * stride];
        let (left, right) = (row[PAD], row[PAD + width - 1]);
        row[..PAD].fill(left);
        row[PAD + width..].fill(right);
    }
    let (top, rest) = plane.split_at_mut(PAD * stride);
    let first = rest[..stride].to_vec();
    for r in top.chunks_exact_mut(stride) {
        r.copy_from_slice(&first);
    }
    let last_start = (PAD + height - 1) * stride;
    let (body, bottom) = plane.split_at_mut((PAD + height) * stride);
    let last = &body[last_start..last_start + stride];
    for r in bottom.chunks_exact_mut(stride) {
        r.copy_from_slice(last);
    }
}

/// A Gaussian pyramid: level 0 is the full image, each next level is blurred with the
/// binomial [1 4 6 4 1]/16 and halved (as OpenCV's `pyrDown`).
#[derive(Debug, Clone, Default)]
pub struct Pyramid {
    levels: Vec<Level>,
    scratch: Vec<f32>,
}

impl Pyramid {
    /// Builds a pyramid of at most `levels` levels (fewer if the image gets smaller than 8 px).
    pub fn new(img: &GrayImage, levels: usize) -> Self {
        let mut p = Self::default();
        p.rebuild(img, levels);
        p
    }

    /// Rebuilds in place, reusing the buffers.
    pub fn rebuild(&mut self, img: &GrayImage, levels: usize) {
        let levels = levels.max(1);
        let (w, h) = (img.width() as usize, img.height() as usize);
        self.levels.resize_with(levels, Level::default);
        let l0 = &mut self.levels[0];
        l0.resize(w, h);
        if w == 0 || h == 0 {
            self.levels.truncate(1);
            return;
        }
        let stride = l0.stride;
        l0.image[PAD * stride..(PAD + h) * stride]
            .par_chunks_mut(stride)
            .zip(img.as_raw().par_chunks(w))
            .with_min_len(ROWS_PER_TASK)
            .for_each(|(dst, src)| {
                for (d, s) in dst[PAD..PAD + w].iter_mut().zip(src) {
                    *d = *s as f32;
                }
            });
        replicate_border(&mut l0.image, w, h);
        let mut count = 1;
        while count < levels {
            let (pw, ph) = (self.levels[count - 1].width, self.levels[count - 1].height);
            let (nw, nh) = (pw.div_ceil(2), ph.div_ceil(2));
            if nw < 8 || nh < 8 {
                break;
            }
            let (done, rest) = self.levels.split_at_mut(count);
            downsample(&done[count - 1], &mut rest[0], &mut self.scratch, nw, nh);
            count += 1;
        }
        self.levels.truncate(count);
    }

    /// The levels, finest first.
    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// The size of level 0.
    pub fn size(&self) -> (usize, usize) {
        self.levels.first().map_or((0, 0), |l| (l.width, l.height))
    }
}

/// Blur with [1 4 6 4 1]/16 and decimate by 2. The source's border supplies the taps beyond
/// its edges, so there is no clamping.
fn downsample(src: &Level, dst: &mut Level, scratch: &mut Vec<f32>, nw: usize, nh: usize) {
    let h = src.height;
    let ss = src.stride;
    // Horizontal pass over the source rows −2..h+2 (padded rows), decimated to nw columns.
    let rows = h + 4;
    scratch.clear();
    scratch.resize(rows * nw, 0.0);
    scratch
        .par_chunks_mut(nw)
        .enumerate()
        .with_min_len(rows_per_task(rows * nw))
        .for_each(|(r, out)| {
            let y = r as isize - 2;
            let row = &src.image[src.index(0, y) - PAD..][..ss];
            for (x, o) in out.iter_mut().enumerate() {
                let c = PAD + 2 * x;
                *o = (row[c - 2] + row[c + 2] + 4.0 * (row[c - 1] + row[c + 1]) + 6.0 * row[c])
                    * (1.0 / 16.0);
            }
        });
    dst.resize(nw, nh);
    let ds = dst.stride;
    let scratch = &*scratch;
    dst.image[PAD * ds..(PAD + nh) * ds]
        .par_chunks_mut(ds)
        .enumerate()
        .with_min_len(rows_per_task(nw * nh))
        .for_each(|(y, out)| {
            // Output row y takes source rows 2y−2..2y+2, which are scratch rows 2y..2y+4.
            let r = |k: usize| &scratch[(2 * y + k) * nw..][..nw];
            let (a, b, m, d, e) = (r(0), r(1), r(2), r(3), r(4));
            for (x, o) in out[PAD..PAD + nw].iter_mut().enumerate() {
                *o = (a[x] + e[x] + 4.0 * (b[x] + d[x]) + 6.0 * m[x]) * (1.0 / 16.0);
            }
        });
    replicate_border(&mut dst.image, nw, nh);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_coarser_level_needs_only_the_blur_it_lacks() {
        assert_eq!(remaining_sigma(1.4, 0), 1.4);
        // Level 1 carries a variance of 1 px² already: √(1.4² − 1) / 2.
        assert!((remaining_sigma(1.4, 1) - 0.4899).abs() < 1e-4);
        assert_eq!(remaining_sigma(0.8, 1), 0.0);
        // Level 2: 1 + 4 = 5 px².
        assert!((remaining_sigma(3.0, 2) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_full_level_as_grey_is_the_image() {
        let img = GrayImage::from_fn(37, 21, |x, y| image::Luma([(x * 7 + y * 13) as u8]));
        let pyramid = Pyramid::new(&img, 2);
        let mut out = GrayImage::new(1, 1);
        pyramid.levels()[0].to_gray_into(&mut out);
        assert_eq!(out, img);
        pyramid.levels()[1].to_gray_into(&mut out);
        assert_eq!(out.dimensions(), (19, 11));
    }
}
