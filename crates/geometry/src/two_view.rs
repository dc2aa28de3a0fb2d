//! Two-view geometry on bearings: the essential matrix (8-point), the fundamental matrix on
//! pixels (Hartley-normalised 8-point), decomposition with cheirality, Sampson error.
//!
//! Convention: `second_from_first = (R, t)` maps first-camera points into the second camera,
//! `p₂ = R p₁ + t`; then the bearings satisfy `f₂ᵀ E f₁ = 0` with `E = [t]× R`.

use nalgebra::{Matrix3, Point2, Rotation3, SVector, Vector3};

use crate::error::{check_bearings, check_finite, check_len, check_min, GeometryError};
use crate::lie::skew;
use crate::linalg::null_vector_svd;
use crate::pose::CameraFromCamera;

/// Below this σ₈/σ₁ (of the constraint matrix) the 8-point null space is not unique.
const DEGENERATE_RATIO: f64 = 1e-9;

/// `E = [t]× R` of a relative pose.
pub fn essential_from_pose(second_from_first: &CameraFromCamera) -> Matrix3<f64> {
    skew(second_from_first.translation()) * second_from_first.rotation().matrix()
}

/// Projects a 3x3 matrix onto the essential manifold: singular values (1, 1, 0).
pub fn enforce_essential(e: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = e.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) * v_t,
        _ => *e,
    }
}

/// The linear 8-point essential matrix from at least 8 bearing pairs (`f₂ᵀ E f₁ = 0`),
/// projected onto the essential manifold. Bearings need not be unit length.
pub fn essential_8pt(
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
) -> Result<Matrix3<f64>, GeometryError> {
    check_bearings("essential_8pt", f1, f2, 8)?;
    let rows: Vec<SVector<f64, 9>> = f1
        .iter()
        .zip(f2)
        .map(|(a, b)| {
            let (a, b) = (a.normalize(), b.normalize());
            SVector::<f64, 9>::from_fn(|k, _| b[k / 3] * a[k % 3])
        })
        .collect();
    let (e, _, second) = null_vector_svd(&rows).ok_or(GeometryError::Degenerate("SVD failed"))?;
    if second < DEGENERATE_RATIO {
        return Err(GeometryError::Degenerate("the correspondences do not determine E (zero baseline, or points on a critical surface)"));
    }
    Ok(enforce_essential(&Matrix3::from_row_slice(e.as_slice())))
}

/// Hartley normalisation ("In Defense of the Eight-Point Algorithm", 1997): the similarity
/// that moves the centroid of `points` to 0 and scales their mean distance to √2.
pub fn hartley(points: &[Point2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + Vector3::new(p.x, p.y, 0.0))
        / n;
    let mean: f64 = points
        .iter()
        .map(|p| ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if mean > 1e-12 {
        std::f64::consts::SQRT_2 / mean
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// The normalised 8-point fundamental matrix from at least 8 pixel pairs (`x₂ᵀ F x₁ = 0`),
/// with Hartley normalisation and rank-2 enforcement; scaled to unit Frobenius norm.
pub fn fundamental_8pt(
    x1: &[Point2<f64>],
    x2: &[Point2<f64>],
) -> Result<Matrix3<f64>, GeometryError> {
    check_len("fundamental_8pt pixels", x1.len(), x2.len())?;
    check_min("fundamental_8pt", 8, x1.len())?;
    check_finite(
        "fundamental_8pt",
        x1.iter().chain(x2).flat_map(|p| [&p.x, &p.y]),
    )?;
    let (t1, t2) = (hartley(x1), hartley(x2));
    let rows: Vec<SVector<f64, 9>> = x1
        .iter()
        .zip(x2)
        .map(|(a, b)| {
            let a = t1 * Vector3::new(a.x, a.y, 1.0);
            let b = t2 * Vector3::new(b.x, b.y, 1.0);
            SVector::<f64, 9>::from_fn(|k, _| b[k / 3] * a[k % 3])
        })
        .collect();
    let (f, _, second) = null_vector_svd(&rows).ok_or(GeometryError::Degenerate("SVD failed"))?;
    if second < DEGENERATE_RATIO {
        return Err(GeometryError::Degenerate(
            "the correspondences do not determine F",
        ));
    }
    let f = Matrix3::from_row_slice(f.as_slice());
    // Rank 2: zero the smallest singular value.
    let svd = f.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(GeometryError::Degenerate("SVD of F failed"));
    };
    let mut s = svd.singular_values;
    s[2] = 0.0;
    let f = t2.transpose() * (u * Matrix3::from_diagonal(&s) * v_t) * t1;
    let norm = f.norm();
    if !(norm > 0.0) {
        return Err(GeometryError::Degenerate("F vanished"));
    }
    Ok(f / norm)
}

/// `E = K₂ᵀ F K₁`, projected onto the essential manifold.
pub fn essential_from_fundamental(
    f: &Matrix3<f64>,
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
) -> Matrix3<f64> {
    enforce_essential(&(k2.transpose() * f * k1))
}

/// The Sampson distance (first-order geometric error, squared pixels) of a pixel pair under
/// a fundamental matrix: `(x₂ᵀFx₁)² / ((Fx₁)₁² + (Fx₁)₂² + (Fᵀx₂)₁² + (Fᵀx₂)₂²)`.
pub fn sampson_error(f: &Matrix3<f64>, x1: &Point2<f64>, x2: &Point2<f64>) -> f64 {
    let a = Vector3::new(x1.x, x1.y, 1.0);
    let b = Vector3::new(x2.x, x2.y, 1.0);
    let fa = f * a;
    let ftb = f.transpose() * b;
    let num = b.dot(&fa);
    let den = fa.x * fa.x + fa.y * fa.y + ftb.x * ftb.x + ftb.y * ftb.y;
    if den <= 0.0 {
        f64::INFINITY
    } else {
        num * num / den
    }
}

/// The angular distance (rad, as a sine) of a bearing pair from satisfying `E`: the larger of
/// the angles of `f₂` to the epipolar plane of `f₁` and of `f₁` to that of `f₂`.
pub fn epipolar_angle(e: &Matrix3<f64>, f1: &Vector3<f64>, f2: &Vector3<f64>) -> f64 {
    let n2 = e * f1;
    let n1 = e.transpose() * f2;
    let d = f2.dot(&n2).abs();
    let a = d / (n2.norm() * f2.norm()).max(1e-300);
    let b = d / (n1.norm() * f1.norm()).max(1e-300);
    a.max(b)
}

/// The four `(R, t)` with `E ∝ [t]× R`, `|t| = 1`.
pub fn decompose_essential(e: &Matrix3<f64>) -> Result<[CameraFromCamera; 4], GeometryError> {
    check_finite("decompose_essential", e.iter())?;
    let svd = e.svd(true, true);
    let (Some(mut u), Some(mut v_t)) = (svd.u, svd.v_t) else {
        return Err(GeometryError::Degenerate("SVD of E failed"));
    };
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v_t.determinant() < 0.0 {
        v_t = -v_t;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let r1 = Rotation3::from_matrix_unchecked(u * w * v_t);
    let r2 = Rotation3::from_matrix_unchecked(u * w.transpose() * v_t);
    let t: Vector3<f64> = u.column(2).into_owned();
    Ok([
        CameraFromCamera::from_parts(r1, t),
        CameraFromCamera::from_parts(r1, -t),
        CameraFromCamera::from_parts(r2, t),
        CameraFromCamera::from_parts(r2, -t),
    ])
}

/// Depths `(λ₁, λ₂)` along `f₁` (first camera) and `f₂` (second camera) of the midpoint
/// triangulation under `second_from_first`; `None` for parallel rays.
pub fn midpoint_depths(
    second_from_first: &CameraFromCamera,
    f1: &Vector3<f64>,
    f2: &Vector3<f64>,
) -> Option<(f64, f64)> {
    // λ₁ R f₁ + t ≈ λ₂ f₂: least squares in (λ₁, λ₂).
    let a = second_from_first.rotation() * f1;
    let b = f2;
    let t = second_from_first.translation();
    let (aa, ab, bb) = (a.dot(&a), a.dot(b), b.dot(b));
    let det = aa * bb - ab * ab;
    if det <= 1e-14 * aa * bb {
        return None;
    }
    let (at, bt) = (a.dot(t), b.dot(t));
    let l1 = (-bb * at + ab * bt) / det;
    let l2 = (aa * bt - ab * at) / det;
    Some((l1, l2))
}

/// The candidate of [`decompose_essential`] that puts the most points in front of both
/// cameras, and how many it does. `use_pair` selects the pairs that take part.
pub fn select_by_cheirality(
    candidates: &[CameraFromCamera; 4],
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
    use_pair: impl Fn(usize) -> bool,
) -> (CameraFromCamera, usize) {
    let mut best = (candidates[0], 0usize);
    for c in candidates {
        let count = (0..f1.len())
            .filter(|&i| use_pair(i))
            .filter(|&i| matches!(midpoint_depths(c, &f1[i], &f2[i]), Some((a, b)) if a > 0.0 && b > 0.0))
            .count();
        if count > best.1 {
            best = (*c, count);
        }
    }
    best
}

/// Residual of a bearing pair under `E`, Sampson-normalised for unit bearings:
/// `f₂ᵀ E f₁ / √(|E f₁|² + |Eᵀ f₂|²)` (≈ the angular distance to the epipolar planes).
pub fn epipolar_residual(e: &Matrix3<f64>, f1: &Vector3<f64>, f2: &Vector3<f64>) -> f64 {
    let n2 = e * f1;
    let n1 = e.transpose() * f2;
    let den = (n2.norm_squared() + n1.norm_squared()).sqrt();
    if den > 0.0 {
        f2.dot(&n2) / den
    } else {
        f64::INFINITY
    }
}

/// Refines a relative pose (5 degrees of freedom: rotation and the direction of `t`) by
/// Levenberg–Marquardt on [`epipolar_residual`] over the given pairs, with a Cauchy loss of
/// scale `cauchy` (in the residual's units, ≈ radians) when given, so that the few outliers
/// that pass an inlier test do not pull the estimate. Returns the refined pose with `|t| = 1`.
pub fn refine_relative_pose(
    initial: &CameraFromCamera,
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
    iterations: usize,
    cauchy: Option<f64>,
) -> CameraFromCamera {
    // ρ(s) = c² ln(1 + s/c²) and its IRLS weight ρ'(s) = 1 / (1 + s/c²), for s = r².
    let rho = |s: f64| match cauchy {
        Some(c) => c * c * (s / (c * c)).ln_1p(),
        None => s,
    };
    let weight = |s: f64| match cauchy {
        Some(c) => 1.0 / (1.0 + s / (c * c)),
        None => 1.0,
    };
    use crate::lie::so3_exp;
    let unit = |v: &Vector3<f64>| v.normalize();
    let (a, b): (Vec<_>, Vec<_>) = (f1.iter().map(unit).collect(), f2.iter().map(unit).collect());
    // Parameters: δω (3) on the left of R, δt (2) in the tangent plane of t.
    let apply = |pose: &CameraFromCamera, d: &nalgebra::SVector<f64, 5>| -> CameraFromCamera {
        let t = pose.translation().normalize();
        let basis = crate::refine::tangent_basis(&t);
        let t2 = (t + basis.transpose() * nalgebra::Vector2::new(d[3], d[4])).normalize();
        CameraFromCamera::from_parts(
            so3_exp(&Vector3::new(d[0], d[1], d[2])) * pose.rotation(),
            t2,
        )
    };
    let cost_of = |pose: &CameraFromCamera| -> f64 {
        let e = essential_from_pose(pose);
        a.iter()
            .zip(&b)
            .map(|(p, q)| rho(epipolar_residual(&e, p, q).powi(2)))
            .sum()
    };
    let mut pose =
        CameraFromCamera::from_parts(*initial.rotation(), initial.translation().normalize());
    let mut cost = cost_of(&pose);
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        let e0 = essential_from_pose(&pose);
        let r0: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(p, q)| epipolar_residual(&e0, p, q))
            .collect();
        // Forward-difference Jacobian: 5 parameters, cheap.
        let h = 1e-7;
        let mut jac = vec![nalgebra::SVector::<f64, 5>::zeros(); a.len()];
        for k in 0..5 {
            let mut d = nalgebra::SVector::<f64, 5>::zeros();
            d[k] = h;
            let e = essential_from_pose(&apply(&pose, &d));
            for (i, (p, q)) in a.iter().zip(&b).enumerate() {
                jac[i][k] = (epipolar_residual(&e, p, q) - r0[i]) / h;
            }
        }
        let mut hm = nalgebra::SMatrix::<f64, 5, 5>::zeros();
        let mut g = nalgebra::SVector::<f64, 5>::zeros();
        for (j, r) in jac.iter().zip(&r0) {
            let w = weight(r * r);
            hm += j * j.transpose() * w;
            g += j * (*r * w);
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut damped = hm;
            for k in 0..5 {
                damped[(k, k)] += lambda * hm[(k, k)].max(1e-12);
            }
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = apply(&pose, &step);
            let c = cost_of(&candidate);
            if c < cost {
                improved = step.norm() > 1e-12;
                pose = candidate;
                cost = c;
                lambda = (lambda * 0.1).max(1e-12);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    pose
}
