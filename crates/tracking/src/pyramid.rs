use image::GrayImage;
use rayon::prelude::*;

/// One level of a [`Pyramid`]: the image as f32 and its Scharr gradients (per pixel, /32).
#[derive(Debug, Clone, Default)]
pub struct Level {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Intensities, row-major.
    pub image: Vec<f32>,
    /// ∂I/∂x.
    pub gx: Vec<f32>,
    /// ∂I/∂y.
    pub gy: Vec<f32>,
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
        l0.width = w;
        l0.height = h;
        l0.image.clear();
        l0.image.extend(img.as_raw().iter().map(|&v| v as f32));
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
        for l in &mut self.levels {
            gradients(l);
        }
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

const BINOMIAL: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];

fn downsample(src: &Level, dst: &mut Level, scratch: &mut Vec<f32>, nw: usize, nh: usize) {
    let (w, h) = (src.width, src.height);
    // Horizontal blur + decimation into scratch (h x nw), then vertical into dst.
    scratch.clear();
    scratch.resize(h * nw, 0.0);
    scratch.par_chunks_mut(nw).enumerate().for_each(|(y, row)| {
        let s = &src.image[y * w..(y + 1) * w];
        for (x, out) in row.iter_mut().enumerate() {
            let c = 2 * x as isize;
            let mut acc = 0.0;
            for (k, t) in BINOMIAL.iter().enumerate() {
                let i = (c + k as isize - 2).clamp(0, w as isize - 1) as usize;
                acc += t * s[i];
            }
            *out = acc;
        }
    });
    dst.width = nw;
    dst.height = nh;
    dst.image.clear();
    dst.image.resize(nw * nh, 0.0);
    let scratch = &*scratch;
    dst.image
        .par_chunks_mut(nw)
        .enumerate()
        .for_each(|(y, row)| {
            let c = 2 * y as isize;
            for (x, out) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (k, t) in BINOMIAL.iter().enumerate() {
                    let j = (c + k as isize - 2).clamp(0, h as isize - 1) as usize;
                    acc += t * scratch[j * nw + x];
                }
                *out = acc;
            }
        });
}

/// Scharr gradients `[3 10 3] ⊗ [−1 0 1] / 32`, borders replicated.
fn gradients(l: &mut Level) {
    let (w, h) = (l.width, l.height);
    l.gx.clear();
    l.gx.resize(w * h, 0.0);
    l.gy.clear();
    l.gy.resize(w * h, 0.0);
    let img = &l.image;
    l.gx.par_chunks_mut(w)
        .zip(l.gy.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (gx, gy))| {
            let up = &img[y.saturating_sub(1) * w..][..w];
            let mid = &img[y * w..][..w];
            let down = &img[(y + 1).min(h - 1) * w..][..w];
            for x in 0..w {
                let (l_, r_) = (x.saturating_sub(1), (x + 1).min(w - 1));
                gx[x] = (3.0 * (up[r_] - up[l_])
                    + 10.0 * (mid[r_] - mid[l_])
                    + 3.0 * (down[r_] - down[l_]))
                    / 32.0;
                gy[x] = (3.0 * (down[l_] - up[l_])
                    + 10.0 * (down[x] - up[x])
                    + 3.0 * (down[r_] - up[r_]))
                    / 32.0;
            }
        });
}
