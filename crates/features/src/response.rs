//! Corner responses from the structure tensor `M = Σ_w [Ix² IxIy; IxIy Iy²]`.

use image::GrayImage;
use rayon::prelude::*;

use crate::smooth::{gaussian_blur_into, gaussian_taps, SmoothWorkspace};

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
    /// σ (pixels) of a Gaussian the image is smoothed with before its gradients are taken,
    /// the derivative scale ([`crate::smooth`]); 0 takes them on the image as it is.
    pub smoothing: f32,
}

impl Default for ResponseParams {
    fn default() -> Self {
        Self {
            response: Response::Harris { kappa: 0.04 },
            gradient: Gradient::Sobel,
            window: Window::Box(3),
            smoothing: 0.0,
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
        Window::Gaussian(sigma) => gaussian_taps(sigma.max(0.3)),
    }
}

/// Reusable buffers of [`corner_response_into`]: no allocation after the first frame of a size.
#[derive(Debug, Default, Clone)]
pub struct ResponseWorkspace {
    /// Horizontally windowed gradient products, one plane each (struct of arrays).
    h_xx: Vec<f32>,
    h_xy: Vec<f32>,
    h_yy: Vec<f32>,
    /// The image smoothed at the derivative scale, and the smoothing's buffers.
    smoothed: GrayImage,
    smooth_ws: SmoothWorkspace,
}

/// Computes the corner response of `img`.
pub fn corner_response(img: &GrayImage, params: &ResponseParams) -> ResponseMap {
    let mut out = ResponseMap::default();
    corner_response_into(img, params, &mut ResponseWorkspace::default(), &mut out);
    out
}

/// Rows per rayon task.
const ROWS_PER_TASK: usize = 16;

/// `dst[i] += t · src[i]`, vectorisable.
#[inline]
fn axpy(dst: &mut [f32], t: f32, src: &[f32]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += t * s;
    }
}

/// Computes the corner response of `img` into `out`, reusing `ws`.
///
/// Struct of arrays throughout: the gradient products of a row, then the separable window as
/// one shifted-slice multiply-add per tap, horizontally and then vertically over rows.
pub fn corner_response_into(
    img: &GrayImage,
    params: &ResponseParams,
    ws: &mut ResponseWorkspace,
    out: &mut ResponseMap,
) {
    let img = if params.smoothing > 0.0 {
        gaussian_blur_into(img, params.smoothing, &mut ws.smooth_ws, &mut ws.smoothed);
        &ws.smoothed
    } else {
        img
    };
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
    for plane in [&mut ws.h_xx, &mut ws.h_xy, &mut ws.h_yy] {
        if plane.len() != w * h {
            plane.clear();
            plane.resize(w * h, 0.0);
        }
    }
    // Pass 1, per row: gradients (columns 1..w−1), products, horizontal window.
    let n = w - 2;
    ws.h_xx
        .par_chunks_mut(w)
        .zip(ws.h_xy.par_chunks_mut(w))
        .zip(ws.h_yy.par_chunks_mut(w))
        .enumerate()
        .with_min_len(ROWS_PER_TASK)
        .for_each_init(
            || (vec![0f32; w], vec![0f32; w], vec![0f32; w]),
            |(pxx, pxy, pyy), (y, ((hxx, hxy), hyy))| {
                hxx.fill(0.0);
                hxy.fill(0.0);
                hyy.fill(0.0);
                if y == 0 || y + 1 >= h {
                    return;
                }
                let row = |yy: usize| &src[yy * w..(yy + 1) * w];
                let (up, mid, down) = (row(y - 1), row(y), row(y + 1));
                let f = |v: &u8| *v as f32;
                let cols = up[..n]
                    .iter()
                    .zip(&up[1..=n])
                    .zip(&up[2..])
                    .zip(mid[..n].iter().zip(&mid[2..]))
                    .zip(down[..n].iter().zip(&down[1..=n]).zip(&down[2..]));
                for (x, ((((ul, uc), ur), (ml, mr)), ((dl, dc), dr))) in cols.enumerate() {
                    let gx =
                        (a * (f(ur) - f(ul)) + b * (f(mr) - f(ml)) + a * (f(dr) - f(dl))) * norm;
                    let gy =
                        (a * (f(dl) - f(ul)) + b * (f(dc) - f(uc)) + a * (f(dr) - f(ur))) * norm;
                    pxx[x + 1] = gx * gx;
                    pxy[x + 1] = gx * gy;
                    pyy[x + 1] = gy * gy;
                }
                // Columns r..w−r: Σ_k taps[k] · p[x + k − r].
                let m = w - 2 * r;
                for (k, &t) in taps.iter().enumerate() {
                    axpy(&mut hxx[r..r + m], t, &pxx[k..k + m]);
                    axpy(&mut hxy[r..r + m], t, &pxy[k..k + m]);
                    axpy(&mut hyy[r..r + m], t, &pyy[k..k + m]);
                }
            },
        );
    // Pass 2, per row: vertical window and the response.
    let (hxx, hxy, hyy) = (&ws.h_xx, &ws.h_xy, &ws.h_yy);
    let response = params.response;
    let maxima: Vec<f32> = out
        .data
        .par_chunks_mut(w)
        .enumerate()
        .with_min_len(ROWS_PER_TASK)
        .map_init(
            || (vec![0f32; w], vec![0f32; w], vec![0f32; w]),
            |(mxx, mxy, myy), (y, row)| {
                if y < border || y + border >= h {
                    return 0.0;
                }
                mxx.fill(0.0);
                mxy.fill(0.0);
                myy.fill(0.0);
                for (k, &t) in taps.iter().enumerate() {
                    let yy = y + k - r;
                    axpy(mxx, t, &hxx[yy * w..(yy + 1) * w]);
                    axpy(mxy, t, &hxy[yy * w..(yy + 1) * w]);
                    axpy(myy, t, &hyy[yy * w..(yy + 1) * w]);
                }
                let range = border..w - border;
                let cells = row[range.clone()]
                    .iter_mut()
                    .zip(&mxx[range.clone()])
                    .zip(mxy[range.clone()].iter().zip(&myy[range]));
                let mut row_max = 0.0f32;
                match response {
                    Response::Harris { kappa } => {
                        for ((o, xx), (xy, yy)) in cells {
                            *o = xx * yy - xy * xy - kappa * (xx + yy) * (xx + yy);
                            row_max = row_max.max(*o);
                        }
                    }
                    Response::ShiTomasi => {
                        // λ_min = ((xx + yy) − √((xx − yy)² + 4 xy²)) / 2
                        for ((o, xx), (xy, yy)) in cells {
                            *o = 0.5 * ((xx + yy) - ((xx - yy) * (xx - yy) + 4.0 * xy * xy).sqrt());
                            row_max = row_max.max(*o);
                        }
                    }
                }
                row_max
            },
        )
        .collect();
    out.max = maxima.into_iter().fold(0.0, f32::max);
}
