use rand::RngExt;

/// A square, tileable grayscale texture with its mip pyramid; values in [0, 1].
#[derive(Debug, Clone)]
pub struct Texture {
    /// Level 0 is `size x size`; each next level halves it.
    levels: Vec<Vec<f32>>,
    size: usize,
}

impl Texture {
    /// A "Mondrian" texture: random solid rectangles at scales from `size / 4` down to 4
    /// texels, drawn on a random base, wrapping at the borders so that the texture tiles.
    pub fn random(rng: &mut impl RngExt, size: usize) -> Self {
        let size = size.next_power_of_two().max(16);
        let mut base = vec![rng.random_range(0.3..0.7f32); size * size];
        let top = size / 4;
        let mut scale = top;
        while scale >= 4 {
            // Full coverage at the coarsest scale, thinning towards the finest, so that the
            // texture has corners at every scale without turning into noise.
            let coverage = 0.75 * (scale as f64 / top as f64).powf(0.4);
            let count = ((size / scale) * (size / scale)) as f64 * coverage;
            let count = count.ceil() as usize;
            for _ in 0..count {
                let (w, h) = (
                    rng.random_range(scale / 2..=scale),
                    rng.random_range(scale / 2..=scale),
                );
                let (x0, y0) = (rng.random_range(0..size), rng.random_range(0..size));
                let value = rng.random_range(0.05..0.95f32);
                for y in y0..y0 + h {
                    let row = (y % size) * size;
                    for x in x0..x0 + w {
                        base[row + x % size] = value;
                    }
                }
            }
            scale /= 2;
        }
        Self::from_level0(base, size)
    }

    fn from_level0(base: Vec<f32>, size: usize) -> Self {
        let mut levels = vec![base];
        let mut s = size;
        while s > 1 {
            let prev = levels.last().map(Vec::as_slice).unwrap_or(&[]);
            let half = s / 2;
            let mut next = vec![0.0f32; half * half];
            for y in 0..half {
                for x in 0..half {
                    let i = 2 * y * s + 2 * x;
                    next[y * half + x] =
                        0.25 * (prev[i] + prev[i + 1] + prev[i + s] + prev[i + s + 1]);
                }
            }
            levels.push(next);
            s = half;
        }
        Self { levels, size }
    }

    /// Bilinear sample of level `l` at texel coordinates of level 0, wrapping.
    fn bilinear(&self, l: usize, u: f64, v: f64) -> f32 {
        let s = self.size >> l;
        let scale = 1.0 / (1u64 << l) as f64;
        // Texel centres of level l sit at (i + ½) · 2^l in level-0 units.
        let x = u * scale - 0.5;
        let y = v * scale - 0.5;
        let (xf, yf) = (x.floor(), y.floor());
        let (ax, ay) = ((x - xf) as f32, (y - yf) as f32);
        let mask = s - 1;
        let x0 = (xf as i64 as usize) & mask;
        let y0 = (yf as i64 as usize) & mask;
        let (x1, y1) = ((x0 + 1) & mask, (y0 + 1) & mask);
        let t = &self.levels[l];
        let top = t[y0 * s + x0] + ax * (t[y0 * s + x1] - t[y0 * s + x0]);
        let bottom = t[y1 * s + x0] + ax * (t[y1 * s + x1] - t[y1 * s + x0]);
        top + ay * (bottom - top)
    }

    /// Trilinear sample at texel coordinates `(u, v)` (level-0 units, wrapping) for a pixel
    /// footprint of `footprint` texels.
    pub fn sample(&self, u: f64, v: f64, footprint: f64) -> f32 {
        let top = (self.levels.len() - 1) as f64;
        let lod = footprint.max(1.0).log2().min(top);
        let l0 = lod.floor() as usize;
        let a = (lod - l0 as f64) as f32;
        let c0 = self.bilinear(l0, u, v);
        if a <= 1e-3 || l0 + 1 >= self.levels.len() {
            return c0;
        }
        c0 + a * (self.bilinear(l0 + 1, u, v) - c0)
    }
}
