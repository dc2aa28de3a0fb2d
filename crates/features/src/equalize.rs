//! Histogram equalisation: global, and contrast-limited adaptive (CLAHE, Zuiderveld 1994).

use image::GrayImage;
use rayon::prelude::*;

/// Global histogram equalisation: maps grey levels through the normalised cumulative histogram.
pub fn equalize_histogram(img: &GrayImage) -> GrayImage {
    let mut hist = [0u32; 256];
    for &v in img.as_raw() {
        hist[v as usize] += 1;
    }
    let lut = lut_from_histogram(&hist);
    let data = img.as_raw().iter().map(|&v| lut[v as usize]).collect();
    GrayImage::from_raw(img.width(), img.height(), data).unwrap_or_else(|| img.clone())
}

fn lut_from_histogram(hist: &[u32; 256]) -> [u8; 256] {
    let total: u64 = hist.iter().map(|&h| h as u64).sum();
    let first = hist.iter().position(|&h| h > 0).unwrap_or(0);
    let cdf_min = hist[first] as u64;
    let mut lut = [0u8; 256];
    let mut acc = 0u64;
    for (i, &h) in hist.iter().enumerate() {
        acc += h as u64;
        lut[i] = if total > cdf_min {
            (((acc.saturating_sub(cdf_min)) as f64 / (total - cdf_min) as f64) * 255.0).round()
                as u8
        } else {
            i as u8
        };
    }
    lut
}

/// CLAHE: per tile of a `tiles_x` x `tiles_y` grid, a histogram clipped at `clip_limit` times
/// its mean bin count (the excess spread over all bins) gives a mapping; each pixel blends
/// the mappings of its four nearest tiles bilinearly. A grid finer than the image is
/// clamped to one pixel per tile.
pub fn clahe(img: &GrayImage, tiles_x: u32, tiles_y: u32, clip_limit: f32) -> GrayImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 {
        return img.clone();
    }
    let (tx, ty) = (
        (tiles_x as usize).clamp(1, w),
        (tiles_y as usize).clamp(1, h),
    );
    blend(img, &tile_luts(img, tx, ty, clip_limit), tx, ty)
}

/// The mapping of every tile: its clipped histogram's cumulative distribution.
fn tile_luts(img: &GrayImage, tx: usize, ty: usize, clip_limit: f32) -> Vec<[u8; 256]> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    let mut luts = vec![[0u8; 256]; tx * ty];
    // One mapping per tile, each from its own pixels: the tiles in parallel.
    luts.par_iter_mut().enumerate().for_each(|(t, lut)| {
        let (i, j) = (t % tx, t / tx);
        let (x0, x1) = (i * w / tx, ((i + 1) * w / tx).max(i * w / tx + 1).min(w));
        let (y0, y1) = (j * h / ty, ((j + 1) * h / ty).max(j * h / ty + 1).min(h));
        let mut hist = [0u32; 256];
        for y in y0..y1 {
            for &v in &src[y * w + x0..y * w + x1] {
                hist[v as usize] += 1;
            }
        }
        let n = ((x1 - x0) * (y1 - y0)) as f32;
        let limit = (clip_limit.max(1.0) * n / 256.0).ceil() as u32;
        let mut excess = 0u32;
        for b in hist.iter_mut() {
            if *b > limit {
                excess += *b - limit;
                *b = limit;
            }
        }
        let (add, rest) = (excess / 256, (excess % 256) as usize);
        for (k, b) in hist.iter_mut().enumerate() {
            *b += add + u32::from(k < rest);
        }
        // Without the min-shift: a clipped tile should not stretch to the full range.
        let mut acc = 0u64;
        for (k, &b) in hist.iter().enumerate() {
            acc += b as u64;
            lut[k] = ((acc as f64 / n as f64) * 255.0).round().min(255.0) as u8;
        }
    });
    luts
}

/// CLAHE's blend of the tile mappings, pixel by pixel.
fn blend(img: &GrayImage, luts: &[[u8; 256]], tx: usize, ty: usize) -> GrayImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    // The column blends are the same for every row: computed once, as each column's weight
    // and runs of columns between the same two tiles, `(first column, end, i0, i1)`.
    let mut weights = Vec::with_capacity(w);
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
    for x in 0..w {
        let (i0, i1, ax) = tile_blend(x, w, tx);
        weights.push(ax);
        match runs.last_mut() {
            Some(r) if (r.2, r.3) == (i0, i1) => r.1 = x + 1,
            _ => runs.push((x, x + 1, i0, i1)),
        }
    }
    // A pixel's four mappings, packed one per byte into a word, per tile row (its first
    // tile, `j0`, decides the second) and run of columns: one lookup per pixel, not four.
    let mut packed = vec![[0u32; 256]; ty * runs.len()];
    for (j0, band) in packed.chunks_mut(runs.len().max(1)).enumerate() {
        let j1 = (j0 + 1).min(ty - 1);
        for (table, &(_, _, i0, i1)) in band.iter_mut().zip(&runs) {
            let (t0, t1) = (&luts[j0 * tx + i0], &luts[j0 * tx + i1]);
            let (b0, b1) = (&luts[j1 * tx + i0], &luts[j1 * tx + i1]);
            for (v, entry) in table.iter_mut().enumerate() {
                *entry = u32::from_le_bytes([t0[v], t1[v], b0[v], b1[v]]);
            }
        }
    }
    let mut out = GrayImage::new(w as u32, h as u32);
    let dst: &mut [u8] = &mut out;
    dst.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (j0, j1, ay) = tile_blend(y, h, ty);
        debug_assert_eq!(j1, (j0 + 1).min(ty - 1));
        pulp::Arch::new().dispatch(BlendRow {
            src: &src[y * w..(y + 1) * w],
            row,
            runs: &runs,
            weights: &weights,
            tables: &packed[j0 * runs.len()..(j0 + 1) * runs.len()],
            ay,
        });
    });
    out
}

/// Samples per block of [`BlendRow`]: the packed mappings are looked up one by one, the
/// blends then run in vectors.
const BLOCK: usize = 16;

/// One row of [`blend`], compiled by pulp for the widest SIMD the CPU has: the same
/// arithmetic, pixel by pixel, at every width (so the same bytes).
struct BlendRow<'a> {
    src: &'a [u8],
    row: &'a mut [u8],
    /// `(first column, end, i0, i1)`: runs of columns between the same two tiles.
    runs: &'a [(usize, usize, usize, usize)],
    /// Each column's weight of its second tile.
    weights: &'a [f32],
    /// Per run, each grey level's four mappings: bytes 0 and 1 the top tiles `i0` and
    /// `i1`, bytes 2 and 3 the bottom ones.
    tables: &'a [[u32; 256]],
    /// The row's weight of its second tile row.
    ay: f32,
}

impl pulp::WithSimd for BlendRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let BlendRow {
            src,
            row,
            runs,
            weights,
            tables,
            ay,
        } = self;
        for (&(x0, x1, _, _), table) in runs.iter().zip(tables) {
            let (d, v, ax) = (&mut row[x0..x1], &src[x0..x1], &weights[x0..x1]);
            let full = d.len() / BLOCK * BLOCK;
            let blocks = d[..full]
                .chunks_exact_mut(BLOCK)
                .zip(v[..full].chunks_exact(BLOCK))
                .zip(ax[..full].chunks_exact(BLOCK));
            for ((d, v), ax) in blocks {
                d.copy_from_slice(&blend_block(table, v, ax, ay));
            }
            // The run's last, partial block, padded.
            let rest = d.len() - full;
            if rest > 0 {
                let (mut pv, mut pa) = ([0u8; BLOCK], [0f32; BLOCK]);
                pv[..rest].copy_from_slice(&v[full..]);
                pa[..rest].copy_from_slice(&ax[full..]);
                d[full..].copy_from_slice(&blend_block(table, &pv, &pa, ay)[..rest]);
            }
        }
    }
}

/// [`BLOCK`] pixels of a run: each one's four mappings looked up at once, then blended.
#[inline(always)]
fn blend_block(table: &[u32; 256], v: &[u8], ax: &[f32], ay: f32) -> [u8; BLOCK] {
    let mut taps = [0u32; BLOCK];
    for (tap, &v) in taps.iter_mut().zip(v) {
        *tap = table[v as usize];
    }
    let mut a = [0f32; BLOCK];
    a.copy_from_slice(&ax[..BLOCK]);
    let mut blended = [0u8; BLOCK];
    for k in 0..BLOCK {
        let byte = |b: u32| ((taps[k] >> (8 * b)) & 0xff) as f32;
        let top = byte(0) * (1.0 - a[k]) + byte(1) * a[k];
        let bottom = byte(2) * (1.0 - a[k]) + byte(3) * a[k];
        // Non-negative: adding ½ and truncating rounds (cheaper than `round`).
        blended[k] = (top * (1.0 - ay) + bottom * ay + 0.5) as u8;
    }
    blended
}

/// The two tiles (of `tiles` along an axis of `len` pixels) whose centres bracket pixel `pos`,
/// and the blend weight of the second: bilinear interpolation between tile mappings.
fn tile_blend(pos: usize, len: usize, tiles: usize) -> (usize, usize, f32) {
    // Tile centres in pixel coordinates.
    let centre = |i: usize| (i as f32 + 0.5) * len as f32 / tiles as f32 - 0.5;
    let f = ((pos as f32 + 0.5) * tiles as f32 / len as f32 - 0.5).clamp(0.0, (tiles - 1) as f32);
    let i0 = f.floor() as usize;
    let i1 = (i0 + 1).min(tiles - 1);
    let a = if i1 > i0 {
        ((pos as f32 - centre(i0)) / (centre(i1) - centre(i0))).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (i0, i1, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blend computed pixel by pixel from [`tile_blend`] of its column and row, as a
    /// reference for [`blend`]'s runs of columns between the same two tiles.
    fn blend_reference(img: &GrayImage, luts: &[[u8; 256]], tx: usize, ty: usize) -> GrayImage {
        let (w, h) = (img.width() as usize, img.height() as usize);
        GrayImage::from_fn(w as u32, h as u32, |x, y| {
            let (i0, i1, ax) = tile_blend(x as usize, w, tx);
            let (j0, j1, ay) = tile_blend(y as usize, h, ty);
            let v = img.get_pixel(x, y)[0] as usize;
            let at = |i: usize, j: usize| luts[j * tx + i][v] as f32;
            let top = at(i0, j0) * (1.0 - ax) + at(i1, j0) * ax;
            let bottom = at(i0, j1) * (1.0 - ax) + at(i1, j1) * ax;
            image::Luma([(top * (1.0 - ay) + bottom * ay + 0.5) as u8])
        })
    }

    #[test]
    fn the_runs_of_columns_blend_every_pixel_as_its_own_tiles_say() {
        for (w, h, tx, ty) in [
            (97, 61, 8, 8),
            (64, 48, 8, 8),
            (13, 7, 13, 3),
            (200, 9, 5, 2),
        ] {
            let img = GrayImage::from_fn(w, h, |x, y| {
                image::Luma([(((x * 37 + y * 11) % 251) ^ ((x * y) % 7)) as u8])
            });
            let luts = tile_luts(&img, tx, ty, 2.0);
            assert_eq!(
                blend(&img, &luts, tx, ty),
                blend_reference(&img, &luts, tx, ty),
                "{w}x{h}, {tx}x{ty} tiles"
            );
            assert_eq!(
                clahe(&img, tx as u32, ty as u32, 2.0),
                blend(&img, &luts, tx, ty)
            );
        }
    }
}
