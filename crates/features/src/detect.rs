//! Corner selection: local maxima of the response, a quality floor, a quota per grid cell,
//! non-maxima suppression by radius, a minimum distance to points already tracked, masks and
//! subpixel refinement.

use image::GrayImage;
use rayon::prelude::*;

use crate::response::{corner_response_into, ResponseMap, ResponseParams, ResponseWorkspace};

/// A detected corner, in pixel coordinates (centre of the top-left pixel = (0, 0)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// Column.
    pub x: f32,
    /// Row.
    pub y: f32,
    /// Corner response.
    pub score: f32,
}

/// Grid-localized detection: the image is cut into cells, each keeps its strongest corners
/// after non-maxima suppression, so that corners cover the whole image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridParams {
    /// Grid rows.
    pub rows: u32,
    /// Grid columns.
    pub cols: u32,
    /// Corners kept per cell at most.
    pub per_cell: u32,
    /// Non-maxima suppression radius between kept corners (pixels).
    pub nms_radius: f32,
    /// Minimum response relative to the best in the cell (0.01 is usual).
    pub min_quality: f32,
    /// Minimum response relative to the best in the image, so that flat cells stay empty.
    pub min_global_quality: f32,
    /// Minimum distance to points already tracked (pixels).
    pub min_distance: f32,
    /// Refine positions to subpixel accuracy by a quadratic fit of the response.
    pub subpixel: bool,
    /// The corner response.
    pub response: ResponseParams,
}

impl Default for GridParams {
    fn default() -> Self {
        Self {
            rows: 4,
            cols: 4,
            per_cell: 40,
            nms_radius: 8.0,
            min_quality: 0.01,
            min_global_quality: 0.001,
            min_distance: 8.0,
            subpixel: true,
            response: ResponseParams::default(),
        }
    }
}

/// Bad detector input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectError {
    /// The mask is not the size of the image.
    #[error("mask is {mask_w}x{mask_h}, image is {img_w}x{img_h}")]
    MaskSize {
        /// Mask width.
        mask_w: u32,
        /// Mask height.
        mask_h: u32,
        /// Image width.
        img_w: u32,
        /// Image height.
        img_h: u32,
    },
    /// A parameter out of range.
    #[error("invalid detector parameter: {0}")]
    InvalidParameter(String),
}

/// Reusable buffers: detection allocates nothing after the first frame of a size.
#[derive(Debug, Default, Clone)]
pub struct DetectWorkspace {
    response: ResponseMap,
    response_ws: ResponseWorkspace,
    candidates: Vec<Vec<(f32, u32, u32)>>,
    occupancy: Occupancy,
}

/// A bucket grid of points for radius queries.
#[derive(Debug, Default, Clone)]
struct Occupancy {
    cell: f32,
    cols: usize,
    rows: usize,
    buckets: Vec<Vec<[f32; 2]>>,
}

impl Occupancy {
    fn reset(&mut self, width: usize, height: usize, cell: f32) {
        self.cell = cell.max(1.0);
        self.cols = (width as f32 / self.cell).ceil() as usize + 1;
        self.rows = (height as f32 / self.cell).ceil() as usize + 1;
        let n = self.cols * self.rows;
        self.buckets.resize_with(n, Vec::new);
        for b in &mut self.buckets[..n] {
            b.clear();
        }
    }

    fn bucket(&self, x: f32, y: f32) -> (usize, usize) {
        let bx = ((x / self.cell).max(0.0) as usize).min(self.cols - 1);
        let by = ((y / self.cell).max(0.0) as usize).min(self.rows - 1);
        (bx, by)
    }

    fn insert(&mut self, x: f32, y: f32) {
        let (bx, by) = self.bucket(x, y);
        self.buckets[by * self.cols + bx].push([x, y]);
    }

    /// Whether any stored point lies within `r` (< the bucket size) of (x, y).
    fn any_within(&self, x: f32, y: f32, r: f32) -> bool {
        if r <= 0.0 {
            return false;
        }
        let (bx, by) = self.bucket(x, y);
        let r2 = r * r;
        for yy in by.saturating_sub(1)..=(by + 1).min(self.rows - 1) {
            for xx in bx.saturating_sub(1)..=(bx + 1).min(self.cols - 1) {
                if self.buckets[yy * self.cols + xx]
                    .iter()
                    .any(|p| (p[0] - x).powi(2) + (p[1] - y).powi(2) < r2)
                {
                    return true;
                }
            }
        }
        false
    }
}

fn check_mask(img: &GrayImage, mask: Option<&GrayImage>) -> Result<(), DetectError> {
    if let Some(m) = mask {
        if m.dimensions() != img.dimensions() {
            return Err(DetectError::MaskSize {
                mask_w: m.width(),
                mask_h: m.height(),
                img_w: img.width(),
                img_h: img.height(),
            });
        }
    }
    Ok(())
}

fn check_params(p: &GridParams) -> Result<(), DetectError> {
    let finite_nonneg = |name: &str, v: f32| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(DetectError::InvalidParameter(format!(
                "{name} must be finite and ≥ 0, got {v}"
            )))
        }
    };
    if p.rows == 0 || p.cols == 0 {
        return Err(DetectError::InvalidParameter(format!(
            "grid must have at least one cell, got {}x{}",
            p.rows, p.cols
        )));
    }
    finite_nonneg("nms_radius", p.nms_radius)?;
    finite_nonneg("min_quality", p.min_quality)?;
    finite_nonneg("min_global_quality", p.min_global_quality)?;
    finite_nonneg("min_distance", p.min_distance)?;
    let sigma = p.response.smoothing;
    if !crate::smooth::is_valid_sigma(sigma) {
        return Err(DetectError::InvalidParameter(format!(
            "smoothing must be a σ in [0, {}] pixels, got {sigma}",
            crate::smooth::MAX_SIGMA
        )));
    }
    Ok(())
}

/// Quadratic-fit offset of a peak from its two neighbours, in [−½, ½].
fn parabola_offset(left: f32, centre: f32, right: f32) -> f32 {
    let den = left - 2.0 * centre + right;
    if den < 0.0 {
        (0.5 * (left - right) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// Grid-localized Harris / Shi–Tomasi: per cell, the strongest local maxima above the quality
/// floors, at least `nms_radius` from each other (across cells too) and `min_distance` from
/// `existing` points, up to `per_cell`; pixels where `mask` is 0 are skipped. Corners are
/// returned cell by cell, strongest first within a cell.
pub fn detect_grid(
    img: &GrayImage,
    mask: Option<&GrayImage>,
    existing: &[[f32; 2]],
    params: &GridParams,
) -> Result<Vec<Corner>, DetectError> {
    let mut out = Vec::new();
    detect_grid_into(
        img,
        mask,
        existing,
        params,
        &mut DetectWorkspace::default(),
        &mut out,
    )?;
    Ok(out)
}

/// [`detect_grid`] with reusable buffers, appending to `out`.
pub fn detect_grid_into(
    img: &GrayImage,
    mask: Option<&GrayImage>,
    existing: &[[f32; 2]],
    params: &GridParams,
    ws: &mut DetectWorkspace,
    out: &mut Vec<Corner>,
) -> Result<(), DetectError> {
    check_mask(img, mask)?;
    check_params(params)?;
    corner_response_into(img, &params.response, &mut ws.response_ws, &mut ws.response);
    let resp = &ws.response;
    let (w, h) = (resp.width, resp.height);
    // A cell is at least one pixel: more rows or columns than pixels would only allocate
    // empty cells.
    let rows = (params.rows as usize).min(h.max(1));
    let cols = (params.cols as usize).min(w.max(1));
    let cells = rows * cols;
    ws.candidates.resize_with(cells, Vec::new);
    for c in &mut ws.candidates[..cells] {
        c.clear();
    }
    let mask = mask.map(|m| m.as_raw().as_slice());
    // The strongest response where corners may be: what the mask hides (a robot's arm, a
    // high-contrast logo) must not raise the floor for the rest of the image.
    let max = match mask {
        None => resp.max,
        Some(m) => resp
            .data
            .iter()
            .zip(m)
            .filter(|(_, &m)| m != 0)
            .fold(0.0f32, |a, (&v, _)| a.max(v)),
    };
    let floor = (params.min_global_quality * max).max(f32::MIN_POSITIVE);
    let b = resp.border.max(1);
    if w > 2 * b && h > 2 * b {
        // Each row of cells scanned on its own, in parallel: a cell's candidates are sorted
        // below by a total order, so the order they are found in does not matter.
        ws.candidates[..cells]
            .par_chunks_mut(cols)
            .enumerate()
            .for_each(|(cy, row_cells)| {
                let rows_of = |cy: usize| (cy * h).div_ceil(rows);
                let (y0, y1) = (rows_of(cy).max(b), rows_of(cy + 1).min(h - b));
                for y in y0..y1 {
                    debug_assert_eq!((y * rows / h).min(rows - 1), cy);
                    local_maxima(resp, y, b, floor, mask, |x, v| {
                        row_cells[(x * cols / w).min(cols - 1)].push((v, x as u32, y as u32));
                    });
                }
            });
    }
    let cell_radius = params.nms_radius.max(params.min_distance).max(1.0);
    ws.occupancy.reset(w, h, cell_radius);
    let mut tracked = Occupancy::default();
    tracked.reset(w, h, params.min_distance.max(1.0));
    for p in existing {
        if p[0].is_finite() && p[1].is_finite() {
            tracked.insert(p[0], p[1]);
        }
    }
    for cell in ws.candidates[..cells].iter_mut() {
        cell.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.2.cmp(&b.2)).then(a.1.cmp(&b.1)));
        let best = cell.first().map_or(0.0, |c| c.0);
        let mut kept = 0;
        for &(v, x, y) in cell.iter() {
            if kept >= params.per_cell || v < params.min_quality * best {
                break;
            }
            let (xf, yf) = (x as f32, y as f32);
            if ws.occupancy.any_within(xf, yf, params.nms_radius)
                || tracked.any_within(xf, yf, params.min_distance)
            {
                continue;
            }
            ws.occupancy.insert(xf, yf);
            let (mut px, mut py) = (xf, yf);
            if params.subpixel {
                let (xu, yu) = (x as usize, y as usize);
                px += parabola_offset(resp.at(xu - 1, yu), v, resp.at(xu + 1, yu));
                py += parabola_offset(resp.at(xu, yu - 1), v, resp.at(xu, yu + 1));
            }
            out.push(Corner {
                x: px,
                y: py,
                score: v,
            });
            kept += 1;
        }
    }
    Ok(())
}

/// The 3x3 local maxima of row `y` of `resp` above `floor` where `mask` allows (ties broken
/// towards the top-left), `b` pixels from the sides, as `found(x, response)`.
fn local_maxima(
    resp: &ResponseMap,
    y: usize,
    b: usize,
    floor: f32,
    mask: Option<&[u8]>,
    mut found: impl FnMut(usize, f32),
) {
    let (w, d) = (resp.width, &resp.data);
    for x in b..w - b {
        let v = d[y * w + x];
        if v <= floor || mask.is_some_and(|m| m[y * w + x] == 0) {
            continue;
        }
        let up = (y - 1) * w + x;
        let down = (y + 1) * w + x;
        let mid = y * w + x;
        if v < d[up - 1]
            || v < d[up]
            || v < d[up + 1]
            || v < d[mid - 1]
            || v <= d[mid + 1]
            || v <= d[down - 1]
            || v <= d[down]
            || v <= d[down + 1]
        {
            continue;
        }
        found(x, v);
    }
}

/// The `n` strongest corners of the whole image, at least `min_distance` apart and from
/// `existing`, above `quality` × the best response (OpenCV's `goodFeaturesToTrack`: "N
/// strongest, uniformly spread").
pub fn detect_strongest(
    img: &GrayImage,
    mask: Option<&GrayImage>,
    existing: &[[f32; 2]],
    n: usize,
    min_distance: f32,
    quality: f32,
    response: &ResponseParams,
) -> Result<Vec<Corner>, DetectError> {
    let params = GridParams {
        rows: 1,
        cols: 1,
        per_cell: n.min(u32::MAX as usize) as u32,
        nms_radius: min_distance,
        min_quality: quality,
        min_global_quality: quality,
        min_distance,
        subpixel: true,
        response: *response,
    };
    detect_grid(img, mask, existing, &params)
}
