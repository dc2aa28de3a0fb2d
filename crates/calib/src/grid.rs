//! Orders checkerboard corner candidates into the board's grid: from a seed, the two board axes
//! are the nearest neighbour and the nearest one across it; the grid grows cell by cell, each
//! new corner predicted from its placed neighbours (so perspective and lens distortion bend the
//! grid without breaking it), and taken when a candidate lies close to the prediction.

use std::collections::{HashMap, VecDeque};

use nalgebra::{Point2, Vector2};

/// The candidates' indices of a complete `cols` x `rows` grid, row by row, oriented so that the
/// board's x (columns) and y (rows) axes turn the image's way (a board seen from its front) and
/// the first corner is the one nearer the image's top-left. `None` when no seed grows into
/// exactly the whole board.
pub(crate) fn order_grid(points: &[Point2<f64>], cols: usize, rows: usize) -> Option<Vec<usize>> {
    if points.len() < cols * rows {
        return None;
    }
    // Seeds: nearest the candidates' centroid first (inside the board, away from clutter).
    let centroid = points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / points.len() as f64;
    let mut seeds: Vec<usize> = (0..points.len()).collect();
    seeds.sort_by(|&a, &b| {
        (points[a].coords - centroid)
            .norm_squared()
            .total_cmp(&(points[b].coords - centroid).norm_squared())
    });
    for &seed in seeds.iter().take(12) {
        if let Some(grid) = grow(points, seed, cols, rows) {
            return Some(grid);
        }
    }
    None
}

/// The candidate nearest `at` within `radius`, not yet used.
fn nearest(points: &[Point2<f64>], used: &[bool], at: &Point2<f64>, radius: f64) -> Option<usize> {
    let mut best = None;
    let mut best_d = radius * radius;
    for (i, p) in points.iter().enumerate() {
        let d = (p - at).norm_squared();
        if !used[i] && d < best_d {
            best_d = d;
            best = Some(i);
        }
    }
    best
}

fn grow(points: &[Point2<f64>], seed: usize, cols: usize, rows: usize) -> Option<Vec<usize>> {
    let s = points[seed];
    // The two axes: the nearest neighbour, and the nearest one not along it (the two shortest
    // independent vectors of a lattice are its sides, not a diagonal).
    let mut by_distance: Vec<usize> = (0..points.len()).filter(|&i| i != seed).collect();
    by_distance.sort_by(|&a, &b| {
        (points[a] - s)
            .norm_squared()
            .total_cmp(&(points[b] - s).norm_squared())
    });
    let u = points[*by_distance.first()?] - s;
    let v = by_distance
        .iter()
        .take(8)
        .map(|&i| points[i] - s)
        .find(|d| {
            let c = d.dot(&u) / (d.norm() * u.norm());
            c.abs() < 0.9 && d.norm() < 3.0 * u.norm()
        })?;
    let mut cell: HashMap<(i32, i32), usize> = HashMap::new();
    let mut used = vec![false; points.len()];
    cell.insert((0, 0), seed);
    used[seed] = true;
    let mut queue = VecDeque::from([(0i32, 0i32)]);
    let limit = (cols.max(rows) as i32) + 1;
    while let Some((i, j)) = queue.pop_front() {
        let p = points[cell[&(i, j)]];
        // The local axes at this cell, from placed neighbours where there are some.
        let axis = |di: i32, dj: i32, fallback: Vector2<f64>| -> Vector2<f64> {
            if let Some(&n) = cell.get(&(i + di, j + dj)) {
                return points[n] - p;
            }
            if let Some(&n) = cell.get(&(i - di, j - dj)) {
                return p - points[n];
            }
            fallback
        };
        let (lu, lv) = (axis(1, 0, u), axis(0, 1, v));
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let key = (i + di, j + dj);
            if cell.contains_key(&key) || key.0.abs() > limit || key.1.abs() > limit {
                continue;
            }
            // Predict from the cell behind when there is one (second-order), else the axes.
            let step = f64::from(di) * lu + f64::from(dj) * lv;
            let pred = match cell.get(&(i - di, j - dj)) {
                Some(&b) => p + (p - points[b]) * 1.0,
                None => p + step,
            };
            let radius = 0.45 * lu.norm().min(lv.norm());
            if let Some(n) = nearest(points, &used, &pred, radius) {
                used[n] = true;
                cell.insert(key, n);
                queue.push_back(key);
            }
        }
        if cell.len() > 4 * cols * rows {
            return None;
        }
    }
    if cell.len() != cols * rows {
        return None;
    }
    // Under strong perspective a diagonal can be shorter than a side, and the grid grows on a
    // sheared basis of the same lattice: shear it back (a unimodular change of indices).
    let extents = |cell: &HashMap<(i32, i32), usize>| {
        let (imin, imax) = cell
            .keys()
            .fold((i32::MAX, i32::MIN), |(a, b), k| (a.min(k.0), b.max(k.0)));
        let (jmin, jmax) = cell
            .keys()
            .fold((i32::MAX, i32::MIN), |(a, b), k| (a.min(k.1), b.max(k.1)));
        (
            imin,
            jmin,
            (imax - imin + 1) as usize,
            (jmax - jmin + 1) as usize,
        )
    };
    let fits =
        |e: (i32, i32, usize, usize)| e.2 * e.3 == cols * rows && (e.2 == cols || e.2 == rows);
    if !fits(extents(&cell)) {
        let sheared = (-2..=2)
            .flat_map(|k| [(k, true), (k, false)])
            .find_map(|(k, on_i)| {
                let m: HashMap<(i32, i32), usize> = cell
                    .iter()
                    .map(|(&(i, j), &n)| (if on_i { (i + k * j, j) } else { (i, j + k * i) }, n))
                    .collect();
                fits(extents(&m)).then_some(m)
            });
        cell = sheared?;
    }
    let (imin, jmin, ni, nj) = extents(&cell);
    // Board (c, r) from grid (i, j): i along the columns unless the extents say otherwise.
    let transpose = !(ni == cols && nj == rows);
    if transpose && !(ni == rows && nj == cols) {
        return None;
    }
    let at = |c: usize, r: usize| -> usize {
        let key = if transpose {
            (imin + r as i32, jmin + c as i32)
        } else {
            (imin + c as i32, jmin + r as i32)
        };
        cell[&key]
    };
    let mut order: Vec<usize> = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (c, r)))
        .map(|(c, r)| at(c, r))
        .collect();
    // Handedness: x then y must turn clockwise in the image (y down), as a board seen from
    // the front; else mirror the columns.
    let ex = points[order[1]] - points[order[0]];
    let ey = points[order[cols]] - points[order[0]];
    if ex.x * ey.y - ex.y * ey.x < 0.0 {
        for r in 0..rows {
            order[r * cols..(r + 1) * cols].reverse();
        }
    }
    // The remaining ambiguity, a half turn: start nearer the top-left.
    let (first, last) = (points[order[0]], points[order[order.len() - 1]]);
    if first.x + first.y > last.x + last.y {
        order.reverse();
    }
    Some(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_a_rotated_grid_with_clutter() {
        let (cols, rows) = (5, 3);
        let angle: f64 = 0.4;
        let (c, s) = (angle.cos(), angle.sin());
        let mut pts = Vec::new();
        for r in 0..rows {
            for k in 0..cols {
                let (x, y) = (k as f64 * 20.0, r as f64 * 20.0);
                pts.push(Point2::new(100.0 + c * x - s * y, 50.0 + s * x + c * y));
            }
        }
        let truth = pts.clone();
        pts.push(Point2::new(400.0, 400.0));
        pts.reverse();
        let order = order_grid(&pts, cols, rows).unwrap();
        let got: Vec<Point2<f64>> = order.iter().map(|&i| pts[i]).collect();
        assert_eq!(got, truth);
        assert!(order_grid(&pts, 6, 3).is_none());
    }
}
