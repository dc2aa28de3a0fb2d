//! The plane-to-image homography by the normalized DLT (Hartley and Zisserman, "Multiple View
//! Geometry", algorithm 4.2).

use monocle_geometry::two_view::hartley;
use nalgebra::{DMatrix, Matrix3, Point2};

use crate::CalibError;

/// `H` with `image ~ H · [plane; 1]`, scaled so that `H[(2, 2)]` is 1 when it can be.
/// Needs 4 or more correspondences, not all on a line.
pub fn homography(
    plane: &[Point2<f64>],
    image: &[Point2<f64>],
) -> Result<Matrix3<f64>, CalibError> {
    if plane.len() != image.len() || plane.len() < 4 {
        return Err(CalibError::Invalid(format!(
            "a homography needs 4 or more point pairs, got {} and {}",
            plane.len(),
            image.len()
        )));
    }
    let (tp, ti) = (hartley(plane), hartley(image));
    let mut a = DMatrix::<f64>::zeros(2 * plane.len(), 9);
    for (k, (p, q)) in plane.iter().zip(image).enumerate() {
        let p = tp * p.to_homogeneous();
        let q = ti * q.to_homogeneous();
        let (x, y, u, v) = (p.x, p.y, q.x, q.y);
        let r = 2 * k;
        a.row_mut(r)
            .copy_from_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
        a.row_mut(r + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
    }
    // The right singular vector of the smallest singular value (of AᵀA, 9x9).
    let ata = a.transpose() * &a;
    let eig = nalgebra::SymmetricEigen::new(ata);
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, v)| if *v < b.1 { (i, *v) } else { b },
        );
    let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    if !(sorted[1] > 1e-12 * sorted[8].max(f64::MIN_POSITIVE)) {
        return Err(CalibError::Degenerate(
            "the board's corners are collinear in the image".into(),
        ));
    }
    let h = eig.eigenvectors.column(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let ti_inv = ti
        .try_inverse()
        .ok_or_else(|| CalibError::Degenerate("image points coincide".into()))?;
    let m = ti_inv * hn * tp;
    let scale = if m[(2, 2)].abs() > 1e-12 {
        m[(2, 2)]
    } else {
        m.norm()
    };
    Ok(m / scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_homography_exactly() {
        let h = Matrix3::new(1.2, 0.1, 30.0, -0.05, 0.9, 12.0, 1e-4, -2e-4, 1.0);
        let plane: Vec<Point2<f64>> = (0..20)
            .map(|i| Point2::new((i % 5) as f64 * 7.0, (i / 5) as f64 * 5.0))
            .collect();
        let image: Vec<Point2<f64>> = plane
            .iter()
            .map(|p| Point2::from_homogeneous(h * p.to_homogeneous()).unwrap())
            .collect();
        let est = homography(&plane, &image).unwrap();
        assert!((est - h).norm() < 1e-9 * h.norm(), "{est}");
        let line: Vec<Point2<f64>> = (0..6)
            .map(|i| Point2::new(i as f64, 2.0 * i as f64))
            .collect();
        assert!(homography(&line, &line).is_err());
    }
}
