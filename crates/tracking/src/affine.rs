//! Affine re-alignment of a track against its template: the patch it had when it was born (in
//! a keyframe), so that the frame-to-frame errors of KLT do not add up along the track.
//!
//! Inverse compositional Lucas–Kanade for an affine warp (Baker & Matthews, "Lucas-Kanade 20
//! Years On: A Unifying Framework", IJCV 2004, section 3.2), with both windows normalised to
//! zero mean and unit variance (the old template saw other exposure and equalisation). The
//! affine model follows a patch that turns, shears and grows as the camera moves, which a
//! translation-only template cannot (Shi & Tomasi, "Good Features to Track", CVPR 1994,
//! monitor their features with it for that reason).
//!
//! The warp maps a window offset `u` (pixels from the template's centre) to `c + M u` in the
//! target image; `M` is stored row-major as `[m00, m01, m10, m11]`.

use nalgebra::{Matrix6, Vector6};

use crate::klt::sample_window;
use crate::pyramid::{Level, PAD};

/// The identity warp matrix.
pub const IDENTITY: [f32; 4] = [1.0, 0.0, 0.0, 1.0];

/// Settings of [`align_affine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineParams {
    /// Window side in pixels (odd, 3..=51).
    pub window: u32,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Stop when the centre moves less than this (pixels) and no corner of the window moves
    /// more.
    pub epsilon: f32,
}

impl Default for AffineParams {
    fn default() -> Self {
        Self {
            window: 21,
            max_iterations: 10,
            epsilon: 0.01,
        }
    }
}

/// Samples of a template patch: `window + 2` on a side, so that the window's gradients can be
/// taken inside it.
pub fn patch_len(window: u32) -> usize {
    let s = window as usize + 2;
    s * s
}

/// Samples the template patch of `window` centred at `centre` of `level` into `out`
/// ([`patch_len`] values); `false` (and `out` untouched) when the patch is not inside the
/// level, or `out` has the wrong length.
pub fn sample_patch(level: &Level, centre: [f32; 2], window: u32, out: &mut [f32]) -> bool {
    let side = window as usize + 2;
    let half = (side / 2) as f32;
    let (x, y) = (centre[0] - half, centre[1] - half);
    let inside = x >= 0.0
        && y >= 0.0
        && x + side as f32 <= level.width as f32 - 1.0
        && y + side as f32 <= level.height as f32 - 1.0;
    if !inside || out.len() != side * side || side > 2 * PAD {
        return false;
    }
    sample_window(level, &level.image, x, y, side, side, out);
    true
}

/// The result of [`align_affine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The template's centre in the target.
    pub centre: [f32; 2],
    /// The warp matrix.
    pub warp: [f32; 4],
    /// Normalised cross-correlation of the template and the warped target window, in [−1, 1].
    pub correlation: f32,
    /// Whether the iterations converged before the cap.
    pub converged: bool,
}

/// Per-thread buffers of [`align_affine`].
#[derive(Debug, Clone, Default)]
pub struct AffineScratch {
    template: Vec<f32>,
    grads: Vec<[f32; 2]>,
    steepest: Vec<[f32; 6]>,
    target: Vec<f32>,
}

/// Aligns `patch` (from [`sample_patch`]) to `level`, starting from the warp `(centre, warp)`.
/// `None` when the template has too little texture to fix six parameters, or when the warped
/// window leaves the image or degenerates. Compiled for the widest SIMD the CPU has, with the
/// same bits at every width (as [`crate::klt`]'s tracking).
pub fn align_affine(
    level: &Level,
    patch: &[f32],
    centre: [f32; 2],
    warp: [f32; 4],
    params: &AffineParams,
    scratch: &mut AffineScratch,
) -> Option<Alignment> {
    pulp::Arch::new().dispatch(AlignAffine {
        level,
        patch,
        centre,
        warp,
        params,
        scratch,
    })
}

/// [`align_affine`]'s arguments, for pulp to inline its body into a function compiled for the
/// CPU's SIMD.
struct AlignAffine<'a> {
    level: &'a Level,
    patch: &'a [f32],
    centre: [f32; 2],
    warp: [f32; 4],
    params: &'a AffineParams,
    scratch: &'a mut AffineScratch,
}

impl pulp::WithSimd for AlignAffine<'_> {
    type Output = Option<Alignment>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.run()
    }
}

impl AlignAffine<'_> {
    /// The body of [`align_affine`], inlined into pulp's SIMD function.
    #[inline(always)]
    fn run(self) -> Option<Alignment> {
        let AlignAffine {
            level,
            patch,
            centre,
            warp,
            params,
            scratch,
        } = self;
        let win = params.window as usize;
        let side = win + 2;
        if patch.len() != side * side || win < 3 || win.is_multiple_of(2) {
            return None;
        }
        let n = win * win;
        let r = (win / 2) as f32;
        let AffineScratch {
            template,
            grads,
            steepest,
            target,
        } = scratch;
        template.clear();
        grads.clear();
        steepest.clear();
        // The template and its Scharr gradients inside the patch's one-pixel border.
        let at = |x: usize, y: usize| patch[y * side + x];
        for y in 1..=win {
            for x in 1..=win {
                template.push(at(x, y));
                let gx = 3.0 * (at(x + 1, y - 1) - at(x - 1, y - 1))
                    + 10.0 * (at(x + 1, y) - at(x - 1, y))
                    + 3.0 * (at(x + 1, y + 1) - at(x - 1, y + 1));
                let gy = 3.0 * (at(x - 1, y + 1) - at(x - 1, y - 1))
                    + 10.0 * (at(x, y + 1) - at(x, y - 1))
                    + 3.0 * (at(x + 1, y + 1) - at(x + 1, y - 1));
                grads.push([gx / 32.0, gy / 32.0]);
            }
        }
        let (mean, std) = mean_std(template);
        if std < 1e-3 {
            return None;
        }
        let inv_std = 1.0 / std;
        for v in template.iter_mut() {
            *v = (*v - mean) * inv_std;
        }
        // Steepest-descent images ∇T ∂W/∂p at the identity, p = (cx, cy, m00, m01, m10, m11),
        // with the offsets scaled by 1/r so that the six columns are of one magnitude.
        let mut h = [[0f32; 6]; 6];
        for (k, g) in grads.iter().enumerate() {
            let (ux, uy) = (((k % win) as f32 - r) / r, ((k / win) as f32 - r) / r);
            let (gx, gy) = (g[0] * inv_std, g[1] * inv_std);
            let sd = [gx, gy, gx * ux, gx * uy, gy * ux, gy * uy];
            for i in 0..6 {
                for j in i..6 {
                    h[i][j] += sd[i] * sd[j];
                }
            }
            steepest.push(sd);
        }
        // H from its upper triangle; a pivot (the square of a factor's diagonal entry) below
        // 1e-6 per pixel means the template does not fix the six parameters.
        let h = Matrix6::from_fn(|i, j| f64::from(h[i.min(j)][i.max(j)]));
        let chol = h.cholesky()?;
        if chol
            .l_dirty()
            .diagonal()
            .iter()
            .any(|d| !(d * d > 1e-6 * n as f64))
        {
            return None;
        }

        let (mut c, mut m) = (centre, warp);
        target.clear();
        target.resize(n, 0.0);
        let mut converged = false;
        let mut correlation = -1.0;
        for _ in 0..params.max_iterations.max(1) {
            let sum = sample_warped(level, c, m, win, target)?;
            let (tm, ts) = mean_std_of_sum(target, sum);
            if ts < 1e-3 {
                return None;
            }
            let inv = 1.0 / ts;
            let mut b = [0f32; 6];
            let mut sq = 0f32;
            for ((j, t), sd) in target.iter().zip(template.iter()).zip(steepest.iter()) {
                let e = (j - tm) * inv - t;
                sq += e * e;
                for (bi, s) in b.iter_mut().zip(sd) {
                    *bi += s * e;
                }
            }
            correlation = 1.0 - 0.5 * sq / n as f32;
            let d = chol.solve(&Vector6::from(b.map(f64::from)));
            // The increment's warp, offsets scaled back: W_Δ(u) = c_Δ + M_Δ u.
            let (dcx, dcy) = (d[0] as f32, d[1] as f32);
            let md = [
                1.0 + d[2] as f32 / r,
                d[3] as f32 / r,
                d[4] as f32 / r,
                1.0 + d[5] as f32 / r,
            ];
            // W(u; p) ← W(W_Δ⁻¹(u); p): M ← M M_Δ⁻¹, c ← c − M M_Δ⁻¹ c_Δ.
            let det = md[0] * md[3] - md[1] * md[2];
            if !(det.abs() > 1e-6) {
                return None;
            }
            let mi = [md[3] / det, -md[1] / det, -md[2] / det, md[0] / det];
            let mm = [
                m[0] * mi[0] + m[1] * mi[2],
                m[0] * mi[1] + m[1] * mi[3],
                m[2] * mi[0] + m[3] * mi[2],
                m[2] * mi[1] + m[3] * mi[3],
            ];
            let step = [mm[0] * dcx + mm[1] * dcy, mm[2] * dcx + mm[3] * dcy];
            c = [c[0] - step[0], c[1] - step[1]];
            let corner_move = r
                * ((mm[0] - m[0]).abs() + (mm[1] - m[1]).abs())
                    .max((mm[2] - m[2]).abs() + (mm[3] - m[3]).abs());
            m = mm;
            if !(c[0].is_finite() && c[1].is_finite() && m.iter().all(|v| v.is_finite())) {
                return None;
            }
            if step[0].hypot(step[1]) < params.epsilon && corner_move < params.epsilon {
                converged = true;
                break;
            }
        }
        Some(Alignment {
            centre: c,
            warp: m,
            correlation,
            converged,
        })
    }
}

/// Bilinear samples of the window warped by `(c, m)`, and their sum (added in order, as
/// `Iterator::sum` adds them: the serial sum overlaps the sampling instead of following it);
/// `None` when a corner of the window leaves the image.
#[inline(always)]
fn sample_warped(
    level: &Level,
    c: [f32; 2],
    m: [f32; 4],
    win: usize,
    out: &mut [f32],
) -> Option<f32> {
    let r = (win / 2) as f32;
    let (w, h) = (level.width as f32 - 1.0, level.height as f32 - 1.0);
    for (sx, sy) in [(-r, -r), (r, -r), (-r, r), (r, r)] {
        let x = c[0] + m[0] * sx + m[1] * sy;
        let y = c[1] + m[2] * sx + m[3] * sy;
        if !(x >= 0.0 && y >= 0.0 && x < w && y < h) {
            return None;
        }
    }
    let img = &level.image;
    let s = level.stride;
    let mut sum = -0.0f32;
    for (j, row) in out.chunks_exact_mut(win).enumerate() {
        let uy = j as f32 - r;
        let (mut x, mut y) = (c[0] - m[0] * r + m[1] * uy, c[1] - m[2] * r + m[3] * uy);
        for o in row {
            // Inside the image (its corners were checked, and it is convex), so x, y ≥ 0 and
            // truncation is the floor (f32::floor is a libm call on baseline x86-64).
            let (xi, yi) = (x as isize, y as isize);
            let (ax, ay) = (x - xi as f32, y - yi as f32);
            let i = level.index(xi, yi);
            let top = img[i] + ax * (img[i + 1] - img[i]);
            let bottom = img[i + s] + ax * (img[i + s + 1] - img[i + s]);
            *o = top + ay * (bottom - top);
            sum += *o;
            x += m[0];
            y += m[2];
        }
    }
    Some(sum)
}

#[inline(always)]
fn mean_std(w: &[f32]) -> (f32, f32) {
    mean_std_of_sum(w, w.iter().sum::<f32>())
}

/// Mean and standard deviation of `w`, whose sum is `sum`.
#[inline(always)]
fn mean_std_of_sum(w: &[f32], sum: f32) -> (f32, f32) {
    let n = w.len() as f32;
    let mean = sum / n;
    let var = w.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, var.sqrt())
}
