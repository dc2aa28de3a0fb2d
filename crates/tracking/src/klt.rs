//! Pyramidal Lucas–Kanade, inverse compositional for translation (Baker & Matthews 2004):
//! the template's gradients and Hessian are computed once per level, each iteration samples
//! the target window, forms `b = Σ (J − T) ∇T` and steps `d −= H⁻¹ b`.

use rayon::prelude::*;

pub use crate::klt_params::{KltParams, Track, TrackError, TrackStatus};
use crate::pyramid::{Level, Pyramid, PAD};

/// The result for a point that is not a finite position.
const INVALID: Track = Track {
    position: [f32::NAN; 2],
    status: TrackStatus::Invalid,
    error: f32::INFINITY,
    forward_backward: f32::INFINITY,
};

/// Per-thread buffers: template values and gradients of one window.
struct Scratch {
    t: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    /// `J − T` of the current iteration.
    e: Vec<f32>,
    /// The template window with a one-pixel ring, for its gradients.
    ring: Vec<f32>,
}

impl Scratch {
    fn new(n: usize, ring: usize) -> Self {
        Self {
            t: vec![0.0; n],
            gx: vec![0.0; n],
            gy: vec![0.0; n],
            e: vec![0.0; n],
            ring: vec![0.0; ring],
        }
    }
}

/// Bilinear samples of `rows` rows of `cols` pixels of `plane` starting at the window's
/// top-left corner (x, y), row after row into `out`; all samples share one subpixel fraction.
/// Borders are replicated.
#[inline(always)]
pub(crate) fn sample_window(
    level: &Level,
    plane: &[f32],
    x: f32,
    y: f32,
    rows: usize,
    cols: usize,
    out: &mut [f32],
) {
    let (xf, yf) = (x.floor(), y.floor());
    sample_window_at(level, plane, (xf, yf), (x - xf, y - yf), rows, cols, out);
}

/// [`sample_window`] from the integer corner `(xf, yf)` (floored values) and the fraction
/// `(ax, ay)`.
#[inline(always)]
fn sample_window_at(
    level: &Level,
    plane: &[f32],
    (xf, yf): (f32, f32),
    (ax, ay): (f32, f32),
    rows: usize,
    cols: usize,
    out: &mut [f32],
) {
    // Windows reach at most PAD − 2 pixels into the replicated border; farther ones are
    // clamped to its edge (the track is out of bounds by then anyway).
    let lim = |v: f32, len: usize, side: usize| {
        v.clamp(-((PAD - 2) as f32), (len + PAD - side - 2) as f32) as isize
    };
    let (x0, y0) = (lim(xf, level.width, cols), lim(yf, level.height, rows));
    let s = level.stride;
    let start = level.index(x0, y0);
    let (w00, w10, w01, w11) = (
        (1.0 - ax) * (1.0 - ay),
        ax * (1.0 - ay),
        (1.0 - ax) * ay,
        ax * ay,
    );
    for (j, o) in out[..rows * cols].chunks_exact_mut(cols).enumerate() {
        let r0 = &plane[start + j * s..][..cols + 1];
        let r1 = &plane[start + (j + 1) * s..][..cols + 1];
        // Shifted slices of equal length: no bounds checks, so the loop vectorises.
        let taps = r0[..cols]
            .iter()
            .zip(&r0[1..])
            .zip(r1[..cols].iter().zip(&r1[1..]));
        for (o, ((a, b), (c, d))) in o.iter_mut().zip(taps) {
            *o = w00 * a + w10 * b + w01 * c + w11 * d;
        }
    }
}

/// The row length of a KLT window of side `win` in the scratch buffers: a whole number of
/// `LANES`, so that every row samples in full vectors. The columns past `win` carry zero
/// template gradients, so they add exactly nothing to the sums.
pub(crate) fn padded_row(win: usize) -> usize {
    win.next_multiple_of(LANES)
}

/// The length of the ring buffer of a window of side `win`: `win + 2` rows of
/// [`ring_row`] values.
fn ring_len(win: usize) -> usize {
    (win + 2) * ring_row(win)
}

/// The row length of the ring buffer: `win + 2` samples, in whole vectors.
fn ring_row(win: usize) -> usize {
    (win + 2).next_multiple_of(LANES)
}

/// The template of side `win` whose top-left pixel is at (x, y) of `level`, into `t`, and its
/// Scharr gradients `[3 10 3] ⊗ [−1 0 1] / 32` into `gx` and `gy`, each in rows of `cols`
/// with zeros past `win`. One bilinear sample of the window with a one-pixel ring, then
/// Scharr on it: bilinear interpolation at one subpixel fraction is a 2x2 convolution, so
/// this equals the level's Scharr gradients interpolated at the window's pixels (the two
/// differ only in the windows that reach the replicated border), at a third of the samples
/// and with no gradient planes to build.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sample_template(
    level: &Level,
    x: f32,
    y: f32,
    win: usize,
    cols: usize,
    ring: &mut [f32],
    t: &mut [f32],
    gx: &mut [f32],
    gy: &mut [f32],
) {
    let rc = ring_row(win);
    // The ring starts one pixel up and left: the same fraction, an integer offset.
    let (xf, yf) = (x.floor(), y.floor());
    sample_window_at(
        level,
        &level.image,
        (xf - 1.0, yf - 1.0),
        (x - xf, y - yf),
        win + 2,
        rc,
        ring,
    );
    for (r, ((t, gx), gy)) in t
        .chunks_exact_mut(cols)
        .zip(gx.chunks_exact_mut(cols))
        .zip(gy.chunks_exact_mut(cols))
        .take(win)
        .enumerate()
    {
        let up = &ring[r * rc..][..win + 2];
        let mid = &ring[(r + 1) * rc..][..win + 2];
        let down = &ring[(r + 2) * rc..][..win + 2];
        let (ul, ur, ml, mr, dl, dr) = (
            &up[..win],
            &up[2..],
            &mid[..win],
            &mid[2..],
            &down[..win],
            &down[2..],
        );
        let (uc, mc, dc) = (&up[1..=win], &mid[1..=win], &down[1..=win]);
        let gradients = (ul.iter().zip(ur).zip(ml.iter().zip(mr)))
            .zip(dl.iter().zip(dr).zip(uc.iter().zip(dc)));
        for ((((ul, ur), (ml, mr)), ((dl, dr), (uc, dc))), (gx, gy)) in
            gradients.zip(gx.iter_mut().zip(gy.iter_mut()))
        {
            *gx = (3.0 * (ur - ul) + 10.0 * (mr - ml) + 3.0 * (dr - dl)) * (1.0 / 32.0);
            *gy = (3.0 * (dl - ul) + 10.0 * (dc - uc) + 3.0 * (dr - ur)) * (1.0 / 32.0);
        }
        t[..win].copy_from_slice(mc);
        t[win..].fill(0.0);
        gx[win..].fill(0.0);
        gy[win..].fill(0.0);
    }
}

/// Lanes of the vectorised reductions: independent partial sums let the compiler use SIMD,
/// which a single serial float accumulator forbids.
const LANES: usize = 8;

/// `(Σ gx², Σ gx gy, Σ gy²)`.
#[inline(always)]
fn structure_tensor(gx: &[f32], gy: &[f32]) -> (f32, f32, f32) {
    (dot(gx, gx), dot(gx, gy), dot(gy, gy))
}

/// The `LANES`-wide blocks of `v` as arrays (the remainder left out): fixed-size rows that
/// the compiler loads as whole vectors.
#[inline]
fn lanes(v: &[f32]) -> impl Iterator<Item = &[f32; LANES]> {
    v.chunks_exact(LANES)
        .filter_map(|c| <&[f32; LANES]>::try_from(c).ok())
}

/// `Σ a b` in `LANES` partial sums (then the remainder), the order every reduction here uses.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut s = [0f32; LANES];
    for (x, y) in lanes(a).zip(lanes(b)) {
        for l in 0..LANES {
            s[l] += x[l] * y[l];
        }
    }
    let tail = a.len() - a.len() % LANES;
    let mut total = s.iter().sum::<f32>();
    for (x, y) in a[tail..].iter().zip(&b[tail..]) {
        total += x * y;
    }
    total
}

/// `b = Σ (J − T) ∇T`, with `J − T` formed in `e` first: two plain dot products vectorise
/// over the lanes, where one loop over both sums paired each lane's two terms instead.
#[inline(always)]
fn steepest_descent(j: &[f32], t: &[f32], gx: &[f32], gy: &[f32], e: &mut [f32]) -> (f32, f32) {
    for ((e, j), t) in e.iter_mut().zip(j).zip(t) {
        *e = j - t;
    }
    (dot(e, gx), dot(e, gy))
}

/// Tracks one point from `prev` to `next` starting from `guess`; returns the position in
/// `next`, the status and the final mean absolute error. Compiled for the widest SIMD the CPU
/// has (pulp's run-time dispatch: [`TrackOne`]); every width gives the same bits, since the
/// sums' order is fixed by their lanes, not by the vector width.
fn track_one(
    prev: &Pyramid,
    next: &Pyramid,
    p: [f32; 2],
    guess: [f32; 2],
    params: &KltParams,
    s: &mut Scratch,
    target: &mut [f32],
) -> ([f32; 2], TrackStatus, f32) {
    pulp::Arch::new().dispatch(TrackOne {
        prev,
        next,
        p,
        guess,
        params,
        s,
        target,
    })
}

/// [`track_one`]'s arguments, for pulp to run its body inside a function compiled for the
/// CPU's SIMD: the body must be inlined there (a closure stays a call, and its loops stay
/// at the build's baseline).
struct TrackOne<'a> {
    prev: &'a Pyramid,
    next: &'a Pyramid,
    p: [f32; 2],
    guess: [f32; 2],
    params: &'a KltParams,
    s: &'a mut Scratch,
    target: &'a mut [f32],
}

impl pulp::WithSimd for TrackOne<'_> {
    type Output = ([f32; 2], TrackStatus, f32);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.run()
    }
}

impl TrackOne<'_> {
    /// The body of [`track_one`], inlined into pulp's SIMD function.
    #[inline(always)]
    fn run(self) -> ([f32; 2], TrackStatus, f32) {
        let TrackOne {
            prev,
            next,
            p,
            guess,
            params,
            s,
            target,
        } = self;
        let win = params.window as usize;
        let half = (win / 2) as f32;
        // Rows padded to whole vectors; `pixels` are the window's own.
        let cols = padded_row(win);
        let n = win * cols;
        let pixels = (win * win) as f32;
        let levels = (params.levels as usize)
            .min(prev.levels().len())
            .min(next.levels().len())
            .max(1);
        let top = levels - 1;
        let scale = (1u32 << top) as f32;
        // Displacement at the current level.
        let mut d = [(guess[0] - p[0]) / scale, (guess[1] - p[1]) / scale];
        let mut error = 0.0;
        for l in (0..levels).rev() {
            let (lp, ln) = (&prev.levels()[l], &next.levels()[l]);
            let f = 1.0 / (1u32 << l) as f32;
            let (px, py) = (p[0] * f - half, p[1] * f - half);
            sample_template(
                lp,
                px,
                py,
                win,
                cols,
                &mut s.ring,
                &mut s.t[..n],
                &mut s.gx[..n],
                &mut s.gy[..n],
            );
            let (a, b, c) = structure_tensor(&s.gx[..n], &s.gy[..n]);
            let det = a * c - b * b;
            let min_eig = 0.5 * ((a + c) - ((a - c) * (a - c) + 4.0 * b * b).sqrt()) / pixels;
            if !(min_eig >= params.min_eigenvalue) || det <= f32::EPSILON {
                return (p, TrackStatus::Textureless, f32::INFINITY);
            }
            let inv = 1.0 / det;
            // Coarse levels only seed the finer ones, whose own iterations remove what is left:
            // their stopping threshold scales with the level's pixel size.
            let eps = params.epsilon * (1u32 << l) as f32;
            let eps2 = eps * eps;
            let mut previous = [0.0f32; 2];
            for iteration in 0..params.max_iterations {
                // A window that has left the level entirely cannot come back.
                let (cx, cy) = (px + d[0] + half, py + d[1] + half);
                if cx < -half
                    || cy < -half
                    || cx > lp.width as f32 + half
                    || cy > lp.height as f32 + half
                {
                    return (
                        [
                            p[0] + d[0] * (1u32 << l) as f32,
                            p[1] + d[1] * (1u32 << l) as f32,
                        ],
                        TrackStatus::OutOfBounds,
                        f32::INFINITY,
                    );
                }
                sample_window(
                    ln,
                    &ln.image,
                    px + d[0],
                    py + d[1],
                    win,
                    cols,
                    &mut target[..n],
                );
                let (bx, by) = steepest_descent(
                    &target[..n],
                    &s.t[..n],
                    &s.gx[..n],
                    &s.gy[..n],
                    &mut s.e[..n],
                );
                // δ = H⁻¹ b with H = [a b; b c].
                let (dx, dy) = ((c * bx - b * by) * inv, (a * by - b * bx) * inv);
                d[0] -= dx;
                d[1] -= dy;
                if !(d[0].is_finite() && d[1].is_finite()) {
                    return (p, TrackStatus::OutOfBounds, f32::INFINITY);
                }
                if dx * dx + dy * dy < eps2 {
                    break;
                }
                // Oscillating between two positions (as OpenCV checks): settle in the middle.
                if iteration > 0
                    && (dx + previous[0]).abs() < 0.01
                    && (dy + previous[1]).abs() < 0.01
                {
                    d[0] += 0.5 * dx;
                    d[1] += 0.5 * dy;
                    break;
                }
                previous = [dx, dy];
            }
            if l == 0 {
                // The last iteration's window, sampled less than ε before the final position.
                error = target[..n]
                    .chunks_exact(cols)
                    .zip(s.t[..n].chunks_exact(cols))
                    .flat_map(|(j, t)| j[..win].iter().zip(&t[..win]))
                    .map(|(j, t)| (j - t).abs())
                    .sum::<f32>()
                    / pixels;
            } else {
                d = [2.0 * d[0], 2.0 * d[1]];
            }
        }
        let q = [p[0] + d[0], p[1] + d[1]];
        let (w, h) = next.size();
        if !(q[0] >= 0.0 && q[1] >= 0.0 && q[0] <= (w - 1) as f32 && q[1] <= (h - 1) as f32) {
            return (q, TrackStatus::OutOfBounds, error);
        }
        (q, TrackStatus::Tracked, error)
    }
}

/// Checks the inputs; returns the parameters to track with: `levels` capped to the pyramid
/// levels at least as large as the window on both sides (a coarser level cannot hold the
/// window, and contributes nothing a finer level does not).
fn validate(prev: &Pyramid, next: &Pyramid, params: &KltParams) -> Result<KltParams, TrackError> {
    if prev.size() != next.size() {
        return Err(TrackError::SizeMismatch(prev.size(), next.size()));
    }
    params.validate()?;
    let win = params.window as usize;
    let fits = |pyramid: &Pyramid| {
        pyramid
            .levels()
            .iter()
            .take_while(|l| l.width >= win && l.height >= win)
            .count()
    };
    let usable = fits(prev).min(fits(next));
    if usable == 0 {
        let (width, height) = prev.size();
        return Err(TrackError::WindowLargerThanImage {
            width,
            height,
            window: win,
        });
    }
    Ok(KltParams {
        levels: params.levels.min(usable as u32),
        ..*params
    })
}

/// Tracks `points` of `prev` into `next` (optionally from predicted `guesses`), with the
/// forward–backward check when enabled. One [`Track`] per point, in order.
pub fn track(
    prev: &Pyramid,
    next: &Pyramid,
    points: &[[f32; 2]],
    guesses: Option<&[[f32; 2]]>,
    params: &KltParams,
) -> Result<Vec<Track>, TrackError> {
    let mut out = Vec::with_capacity(points.len());
    track_into(prev, next, points, guesses, params, &mut out)?;
    Ok(out)
}

/// The indices of `points` in the order of their rows (`y` by `f32::total_cmp`, ties in input
/// order), into `order`. Work over image windows in this order reads each image row
/// from cache for every window that shares it.
fn raster_order(points: &[[f32; 2]], order: &mut Vec<u32>) {
    order.clear();
    order.extend(0..points.len() as u32);
    order.sort_by(|&a, &b| points[a as usize][1].total_cmp(&points[b as usize][1]));
}

/// [`track`] into `out` (cleared first). Runs across threads for more than 64 points; the
/// result does not depend on the thread count.
///
/// The points are tracked in the order of their rows, and the results returned in the input
/// order: consecutive windows then share image rows, which stay in cache, where the input
/// order (a track list's birth order, a detector's strength order) reads every window's rows
/// from memory. Each point's result does not depend on that order.
pub fn track_into(
    prev: &Pyramid,
    next: &Pyramid,
    points: &[[f32; 2]],
    guesses: Option<&[[f32; 2]]>,
    params: &KltParams,
    out: &mut Vec<Track>,
) -> Result<(), TrackError> {
    let params = &validate(prev, next, params)?;
    if let Some(g) = guesses {
        if g.len() != points.len() {
            return Err(TrackError::GuessCount {
                guesses: g.len(),
                points: points.len(),
            });
        }
    }
    let win = params.window as usize;
    let n = win * padded_row(win);
    let one = |(i, p): (usize, &[f32; 2]), (s, target): &mut (Scratch, Vec<f32>)| -> Track {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Track {
                position: *p,
                ..INVALID
            };
        }
        let guess = guesses.map_or(*p, |g| {
            if g[i][0].is_finite() && g[i][1].is_finite() {
                g[i]
            } else {
                *p
            }
        });
        let (q, status, error) = track_one(prev, next, *p, guess, params, s, target);
        let mut t = Track {
            position: q,
            status,
            error,
            forward_backward: 0.0,
        };
        if status == TrackStatus::Tracked {
            if let Some(max_fb) = params.max_forward_backward {
                let backward = KltParams {
                    levels: match params.backward_levels {
                        0 => params.levels,
                        l => l.min(params.levels),
                    },
                    ..*params
                };
                let (back, back_status, _) = track_one(next, prev, q, *p, &backward, s, target);
                let fb = ((back[0] - p[0]).powi(2) + (back[1] - p[1]).powi(2)).sqrt();
                t.forward_backward = fb;
                if back_status != TrackStatus::Tracked || !(fb <= max_fb) {
                    t.status = TrackStatus::ForwardBackward;
                }
            }
        }
        t
    };
    out.clear();
    if points.len() > 64 {
        let mut order = Vec::new();
        raster_order(points, &mut order);
        let mut raster = Vec::with_capacity(points.len());
        order
            .par_iter()
            .map_init(
                || (Scratch::new(n, ring_len(win)), vec![0.0f32; n]),
                |scratch, &i| one((i as usize, &points[i as usize]), scratch),
            )
            .collect_into_vec(&mut raster);
        out.resize(points.len(), INVALID);
        for (&i, t) in order.iter().zip(&raster) {
            out[i as usize] = *t;
        }
    } else {
        let mut scratch = (Scratch::new(n, ring_len(win)), vec![0.0f32; n]);
        out.extend(
            points
                .iter()
                .enumerate()
                .map(|item| one(item, &mut scratch)),
        );
    }
    Ok(())
}
