//! Absolute pose from bearings to known world points: P3P (all real solutions) and DLT.

use nalgebra::{Matrix3, Point3, Rotation3, SVector, Vector3};

use crate::error::{check_len, check_min, check_points_and_vectors_finite, GeometryError};
use crate::linalg::NormalEquations;
use crate::poly;
use crate::pose::CameraFromWorld;

/// Every real P3P solution for three bearings (camera frame, any length) of three world points.
///
/// Grunert's formulation: with distances `sᵢ` along the unit bearings `jᵢ`, the law of cosines
/// gives `sᵢ² + sⱼ² − 2 sᵢ sⱼ cos θᵢⱼ = dᵢⱼ²`. Substituting `s₂ = u s₁`, `s₃ = v s₁` and
/// eliminating `u` (Haralick et al., IJCV 1994, §2) leaves a quartic in `v`; the pose follows
/// by aligning the two triangles. Each solution is polished by Newton on the three distance
/// equations. Collinear world points are an error.
pub fn p3p(
    bearings: &[Vector3<f64>; 3],
    points: &[Point3<f64>; 3],
) -> Result<Vec<CameraFromWorld>, GeometryError> {
    check_points_and_vectors_finite("p3p", &points[..], &bearings[..])?;
    let j = [
        bearings[0].normalize(),
        bearings[1].normalize(),
        bearings[2].normalize(),
    ];
    if j.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(GeometryError::Degenerate("zero-length bearing"));
    }
    let (p1, p2, p3) = (&points[0], &points[1], &points[2]);
    let a2 = (p2 - p3).norm_squared();
    let b2 = (p1 - p3).norm_squared();
    let c2 = (p1 - p2).norm_squared();
    let area = (p2 - p1).cross(&(p3 - p1)).norm();
    let longest = a2.max(b2).max(c2);
    if !(area > 1e-10 * longest) {
        return Err(GeometryError::Degenerate("collinear world points"));
    }
    let (ca, cb, cg) = (j[1].dot(&j[2]), j[0].dot(&j[2]), j[0].dot(&j[1]));
    let m = (a2 - c2) / b2;
    // u = N(v) / (2 D(v)), and the (1)-(2) equation in u, times 4 D², is a quartic Q(v).
    let n = [1.0 + m, -2.0 * m * cb, m - 1.0];
    let d = [cg, -ca];
    let k = [1.0, -2.0 * cb, 1.0];
    let d2 = poly::mul(&d, &d);
    let q = poly::add_scaled(&poly::mul(&n, &n), -4.0 * cg, &poly::mul(&n, &d));
    let q = poly::add_scaled(&q, 4.0, &d2);
    let q = poly::add_scaled(&q, -4.0 * c2 / b2, &poly::mul(&k, &d2));
    let mut out = Vec::with_capacity(4);
    for v in poly::real_roots(&q) {
        let dv = cg - ca * v;
        if v <= 0.0 || dv.abs() < 1e-12 {
            continue;
        }
        let u = poly::eval(&n, v).0 / (2.0 * dv);
        let denom = 1.0 + u * u - 2.0 * u * cg;
        if u <= 0.0 || denom <= 0.0 {
            continue;
        }
        let s1 = (c2 / denom).sqrt();
        let s = polish_distances([s1, u * s1, v * s1], [ca, cb, cg], [a2, b2, c2]);
        if s.iter().any(|x| !(*x > 0.0)) {
            continue;
        }
        let cam = [j[0] * s[0], j[1] * s[1], j[2] * s[2]];
        if let Some(pose) = align_triangles(&cam, points) {
            out.push(pose);
        }
    }
    Ok(out)
}

/// Newton steps on `F(s) = (s₂² + s₃² − 2s₂s₃ cα − a², s₁² + s₃² − 2s₁s₃ cβ − b², s₁² + s₂² − 2s₁s₂ cγ − c²)`.
fn polish_distances(mut s: [f64; 3], cos: [f64; 3], d2: [f64; 3]) -> [f64; 3] {
    let [ca, cb, cg] = cos;
    for _ in 0..3 {
        let f = Vector3::new(
            s[1] * s[1] + s[2] * s[2] - 2.0 * s[1] * s[2] * ca - d2[0],
            s[0] * s[0] + s[2] * s[2] - 2.0 * s[0] * s[2] * cb - d2[1],
            s[0] * s[0] + s[1] * s[1] - 2.0 * s[0] * s[1] * cg - d2[2],
        );
        let jac = Matrix3::new(
            0.0,
            2.0 * s[1] - 2.0 * s[2] * ca,
            2.0 * s[2] - 2.0 * s[1] * ca,
            2.0 * s[0] - 2.0 * s[2] * cb,
            0.0,
            2.0 * s[2] - 2.0 * s[0] * cb,
            2.0 * s[0] - 2.0 * s[1] * cg,
            2.0 * s[1] - 2.0 * s[0] * cg,
            0.0,
        );
        let Some(step) = jac.lu().solve(&f) else {
            break;
        };
        let next = [s[0] - step[0], s[1] - step[1], s[2] - step[2]];
        if next.iter().any(|x| !x.is_finite()) {
            break;
        }
        s = next;
    }
    s
}

/// An orthonormal frame of a triangle: `e₁` along `q₂ − q₁`, `e₃` normal to the triangle.
fn triad(q: &[Vector3<f64>; 3]) -> Option<Matrix3<f64>> {
    let e1 = (q[1] - q[0]).try_normalize(1e-300)?;
    let e3 = e1.cross(&(q[2] - q[0])).try_normalize(1e-300)?;
    let e2 = e3.cross(&e1);
    Some(Matrix3::from_columns(&[e1, e2, e3]))
}

/// The rigid transform taking world triangle `p` onto camera triangle `c` (congruent).
fn align_triangles(c: &[Vector3<f64>; 3], p: &[Point3<f64>; 3]) -> Option<CameraFromWorld> {
    let fc = triad(c)?;
    let fw = triad(&[p[0].coords, p[1].coords, p[2].coords])?;
    let r = fc * fw.transpose();
    let t = c[0] - r * p[0].coords;
    Some(CameraFromWorld::from_parts(
        Rotation3::from_matrix_unchecked(r),
        t,
    ))
}

/// The DLT pose from at least 6 bearings of non-coplanar world points: the 3x4 `[R | t]` from
/// the null space of `f × (P X) = 0`, with world points normalised for conditioning, projected
/// onto SO(3) and signed so that the points are in front.
pub fn dlt(
    bearings: &[Vector3<f64>],
    points: &[Point3<f64>],
) -> Result<CameraFromWorld, GeometryError> {
    check_len("dlt", bearings.len(), points.len())?;
    check_min("dlt", 6, points.len())?;
    check_points_and_vectors_finite("dlt", points, bearings)?;
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let scale = points
        .iter()
        .map(|p| (p.coords - centroid).norm())
        .sum::<f64>()
        / n;
    if !(scale > 0.0) {
        return Err(GeometryError::Degenerate("all world points coincide"));
    }
    let mut ne = NormalEquations::<12>::new();
    for (f, p) in bearings.iter().zip(points) {
        let f = f.normalize();
        let x = (p.coords - centroid) / scale;
        let xh = [x.x, x.y, x.z, 1.0];
        // Rows of [f]× P X̃ = 0 for P row-major (p₁ p₂ p₃ as unknowns 0..4, 4..8, 8..12).
        let mut r1 = SVector::<f64, 12>::zeros();
        let mut r2 = SVector::<f64, 12>::zeros();
        let mut r3 = SVector::<f64, 12>::zeros();
        for k in 0..4 {
            // (f × q)ₓ = f_y q₃ − f_z q₂, …
            r1[8 + k] = f.y * xh[k];
            r1[4 + k] = -f.z * xh[k];
            r2[k] = f.z * xh[k];
            r2[8 + k] = -f.x * xh[k];
            r3[4 + k] = f.x * xh[k];
            r3[k] = -f.y * xh[k];
        }
        ne.add_row(&r1);
        ne.add_row(&r2);
        ne.add_row(&r3);
    }
    let (p, _, second) = ne.null_vector();
    if second < 1e-7 {
        return Err(GeometryError::Degenerate(
            "coplanar or too few distinct points for DLT (use P3P)",
        ));
    }
    let mut pm = nalgebra::Matrix3x4::from_row_slice(p.as_slice());
    // Sign: points in front (f · P X̃ > 0 for most).
    let front: f64 = bearings
        .iter()
        .zip(points)
        .map(|(f, x)| {
            let x = (x.coords - centroid) / scale;
            f.dot(&(pm * nalgebra::Vector4::new(x.x, x.y, x.z, 1.0)))
                .signum()
        })
        .sum();
    if front < 0.0 {
        pm = -pm;
    }
    let m: Matrix3<f64> = pm.fixed_view::<3, 3>(0, 0).into_owned();
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(GeometryError::Degenerate("SVD failed in DLT"));
    };
    let r = u * v_t;
    if r.determinant() < 0.0 {
        return Err(GeometryError::NoSolution("DLT gave a reflection"));
    }
    let s = svd.singular_values.mean();
    let t_n: Vector3<f64> = pm.column(3) / s;
    // Undo the normalisation: p_c = R (X − c)/σ + t_n, in units of σ ⇒ t = σ t_n − R c.
    let t = t_n * scale - r * centroid;
    Ok(CameraFromWorld::from_parts(
        Rotation3::from_matrix_unchecked(r),
        t,
    ))
}
