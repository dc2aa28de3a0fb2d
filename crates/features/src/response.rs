//! Corner responses from the structure tensor `M = Σ_w [Ix² IxIy; IxIy Iy²]`.

use image::GrayImage;
use rayon::prelude::*;

/// Which corner response to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// `det M − κ (tr M)²` (Harris & Stephens 1988).
    Harris {
        /// κ, typically 0.04–0.06.
        kappa: f32,
    },
    /// The smaller eigenvalue of M (Shi & Tomasi 1994).
    ShiTomasi,
}

/// Gradient operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gradient {
    /// 3x3 Sobel, `[1 2 1] ⊗ [−1 0 1]`.
    Sobel,
    /// 3x3 Scharr, `[3 10 3] ⊗ [−1 0 1]`: better rotational symmetry.
    Scharr,
}

/// Window over which the structure tensor is summed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Window {
    /// A square box of odd side (OpenCV's `blockSize`).
    Box(u32),
    /// A Gaussian of this σ (pixels), truncated at 3σ.
    Gaussian(f32),
}

/// Settings of the corner response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseParams {
    /// Harris or Shi–Tomasi.
    pub response: Response,
    /// Gradient operator.
    pub gradient: Gradient,
    /// Summation window.
    pub window: Window,
}

impl Default for ResponseParams {
    fn default() -> Self {
        Self {
            response: Response::Harris { kappa: 0.04 },
            gradient: Gradient::Sobel,
            window: Window::Box(3),
        }
    }
}

/// A response per pixel, row-major, with its maximum. Borders where the window does not fit
/// are zero.
#[derive(Debug, Clone, Default)]
pub struct ResponseMap {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Responses.
    pub data: Vec<f32>,
    /// Largest response.
    pub max: f32,
    /// Pixels of border that hold no response.
    pub border: usize,
}

impl ResponseMap {
    /// The response at (x, y).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }
}

/// Normalised 1-D window taps.
fn window_taps(w: Window) -> Vec<f32> {
    match w {
        Window::Box(n) => {
            let n = (n.max(1) | 1) as usize;
            vec![1.0 / n as f32; n]
        }
        Window::Gaussian(sigma) => {
            let sigma = sigma.max(0.3);
            let r = (3.0 * sigma).ceil() as i32;
            let taps: Vec<f32> = (-r..=r)
                .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
                .collect();
            let s: f32 = taps.iter().sum();
            taps.into_iter().map(|t| t / s).collect()
        }
    }
}

/// Reusable buffers of [`corner_response_into`]: no allocation after the first frame of a size.
#[derive(Debug, Default, Clone)]
pub struct ResponseWorkspace {
    products: Vec<[f32; 3]>,
    horizontal: Vec<[f32; 3]>,
}

/// Computes the corner response of `img`.
pub fn corner_response(img: &GrayImage, params: &ResponseParams) -> ResponseMap {
    let mut out = ResponseMap::default();
    corner_response_into(img, params, &mut ResponseWorkspace::default(), &mut out);
    out
}

/// Computes the corner response of `img` into `out`, reusing `ws`.
pub fn corner_response_into(
    img: &GrayImage,
    params: &ResponseParams,
    ws: &mut ResponseWorkspace,
    out: &mut ResponseMap,
) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let taps = window_taps(params.window);
    let r = taps.len() / 2;
    let border = r + 1;
    out.width = w;
    out.height = h;
    out.border = border;
    out.data.clear();
    out.data.resize(w * h, 0.0);
    out.max = 0.0;
    if w < 2 * border + 1 || h < 2 * border + 1 {
        return;
    }
    let src = img.as_raw();
    let (a, b) = match params.gradient {
        Gradient::Sobel => (1.0f32, 2.0f32),
        Gradient::Scharr => (3.0, 10.0),
    };
    // Normalise so that a unit-slope ramp has gradient 1 (Sobel /8, Scharr /32).
    let norm = 1.0 / (2.0 * (2.0 * a + b));
    ws.products.clear();
    ws.products.resize(w * h, [0.0; 3]);
    // Gradient products, rows in parallel.
    ws.products
        .par_chunks_mut(w)
        .enumerate()
        .skip(1)
        .take(h - 2)
        .for_each(|(y, row)| {
            let (up, mid, down) = (
                &src[(y - 1) * w..y * w],
                &src[y * w..(y + 1) * w],
                &src[(y + 1) * w..(y + 2) * w],
            );
            for (x, out) in row.iter_mut().enumerate().take(w - 1).skip(1) {
                let p = |r: &[u8], i: usize| r[i] as f32;
                let gx = (a * (p(up, x + 1) - p(up, x - 1))
                    + b * (p(mid, x + 1) - p(mid, x - 1))
                    + a * (p(down, x + 1) - p(down, x - 1)))
                    * norm;
                let gy = (a * (p(down, x - 1) - p(up, x - 1))
                    + b * (p(down, x) - p(up, x))
                    + a * (p(down, x + 1) - p(up, x + 1)))
                    * norm;
                *out = [gx * gx, gx * gy, gy * gy];
            }
        });
    // Separable window: horizontal pass.
    ws.horizontal.clear();
    ws.horizontal.resize(w * h, [0.0; 3]);
    let products = &ws.products;
    ws.horizontal
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(y, row)| {
            let src = &products[y * w..(y + 1) * w];
            for x in r..w - r {
                let mut acc = [0.0f32; 3];
                for (k, t) in taps.iter().enumerate() {
                    let v = src[x + k - r];
                    acc[0] += t * v[0];
                    acc[1] += t * v[1];
                    acc[2] += t * v[2];
                }
                row[x] = acc;
            }
        });
    // Vertical pass and response.
    let horizontal = &ws.horizontal;
    let response = params.response;
    let maxima: Vec<f32> = out
        .data
        .par_chunks_mut(w)
        .enumerate()
        .map(|(y, row)| {
            if y < border || y + border >= h {
                return 0.0;
            }
            let mut row_max = 0.0f32;
            for x in border..w - border {
                let mut m = [0.0f32; 3];
                for (k, t) in taps.iter().enumerate() {
                    let v = horizontal[(y + k - r) * w + x];
                    m[0] += t * v[0];
                    m[1] += t * v[1];
                    m[2] += t * v[2];
                }
                let (xx, xy, yy) = (m[0], m[1], m[2]);
                let value = match response {
                    Response::Harris { kappa } => xx * yy - xy * xy - kappa * (xx + yy) * (xx + yy),
                    Response::ShiTomasi => {
                        // λ_min = (tr − √(tr² − 4 det)) / 2 = ((xx+yy) − √((xx−yy)² + 4xy²)) / 2
                        0.5 * ((xx + yy) - ((xx - yy) * (xx - yy) + 4.0 * xy * xy).sqrt())
                    }
                };
                row[x] = value;
                row_max = row_max.max(value);
            }
            row_max
        })
        .collect();
    out.max = maxima.into_iter().fold(0.0, f32::max);
}
