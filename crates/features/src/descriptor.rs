//! Patch descriptors and matching, for re-initialisation after tracking is lost: a square
//! patch, zero mean and unit norm, so that the dot product of two descriptors is their
//! normalised cross-correlation (NCC).

use image::GrayImage;

/// Descriptors of many points, stored contiguously.
#[derive(Debug, Clone, PartialEq)]
pub struct Descriptors {
    /// Patch side (odd).
    pub size: usize,
    /// `size²` values per point.
    data: Vec<f32>,
    /// Whether each point has a descriptor (not too close to the border, not a flat patch).
    valid: Vec<bool>,
}

impl Descriptors {
    /// Number of points described (valid or not).
    pub fn len(&self) -> usize {
        self.valid.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.valid.is_empty()
    }

    /// The descriptor of point `i`, if it has one.
    pub fn get(&self, i: usize) -> Option<&[f32]> {
        let n = self.size * self.size;
        self.valid
            .get(i)
            .copied()
            .unwrap_or(false)
            .then(|| &self.data[i * n..(i + 1) * n])
    }
}

/// Describes each point by the `size x size` patch around its nearest pixel (`size` is made
/// odd, at least 3). Points whose patch leaves the image, or whose patch is flat, get none.
pub fn describe_patches(img: &GrayImage, points: &[[f32; 2]], size: usize) -> Descriptors {
    let size = size.max(3) | 1;
    let r = (size / 2) as i64;
    let n = size * size;
    let (w, h) = (img.width() as i64, img.height() as i64);
    let src = img.as_raw();
    let mut data = vec![0f32; points.len() * n];
    let mut valid = vec![false; points.len()];
    for (k, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        let (cx, cy) = (p[0].round() as i64, p[1].round() as i64);
        if cx - r < 0 || cy - r < 0 || cx + r >= w || cy + r >= h {
            continue;
        }
        let d = &mut data[k * n..(k + 1) * n];
        for (j, row) in d.chunks_exact_mut(size).enumerate() {
            let y = (cy - r + j as i64) as usize;
            let start = y * w as usize + (cx - r) as usize;
            for (o, v) in row.iter_mut().zip(&src[start..start + size]) {
                *o = *v as f32;
            }
        }
        let mean = d.iter().sum::<f32>() / n as f32;
        d.iter_mut().for_each(|v| *v -= mean);
        let norm = d.iter().map(|v| v * v).sum::<f32>().sqrt();
        // Below one grey level of spread per pixel the patch is flat: no descriptor.
        if norm < (n as f32).sqrt() {
            continue;
        }
        d.iter_mut().for_each(|v| *v /= norm);
        valid[k] = true;
    }
    Descriptors { size, data, valid }
}

/// A match between point `query` of the first set and point `train` of the second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Index in the first set.
    pub query: usize,
    /// Index in the second set.
    pub train: usize,
    /// Normalised cross-correlation in [−1, 1].
    pub ncc: f32,
}

/// Brute-force NCC matching with Lowe's ratio test on the descriptor distance
/// `√(2 − 2 ncc)`: a match is kept if its NCC is at least `min_ncc`, its distance is below
/// `ratio` times that of the second-best candidate, and (with `cross_check`) it is also the
/// best match of its train point.
pub fn match_patches(
    a: &Descriptors,
    b: &Descriptors,
    min_ncc: f32,
    ratio: f32,
    cross_check: bool,
) -> Vec<Match> {
    if a.size != b.size {
        return Vec::new();
    }
    let dist = |ncc: f32| (2.0 - 2.0 * ncc).max(0.0).sqrt();
    let best_of =
        |q: &[f32], set: &Descriptors, skip: Option<usize>| -> (Option<usize>, f32, f32) {
            let (mut best, mut first, mut second) = (None, -2.0f32, -2.0f32);
            for j in 0..set.len() {
                if Some(j) == skip {
                    continue;
                }
                let Some(t) = set.get(j) else { continue };
                let ncc: f32 = q.iter().zip(t).map(|(x, y)| x * y).sum();
                if ncc > first {
                    second = first;
                    first = ncc;
                    best = Some(j);
                } else if ncc > second {
                    second = ncc;
                }
            }
            (best, first, second)
        };
    let mut out = Vec::new();
    for i in 0..a.len() {
        let Some(q) = a.get(i) else { continue };
        let (Some(j), first, second) = best_of(q, b, None) else {
            continue;
        };
        if first < min_ncc || dist(first) >= ratio * dist(second) {
            continue;
        }
        if cross_check {
            let (back, _, _) = best_of(b.get(j).unwrap_or(q), a, None);
            if back != Some(i) {
                continue;
            }
        }
        out.push(Match {
            query: i,
            train: j,
            ncc: first,
        });
    }
    out
}
