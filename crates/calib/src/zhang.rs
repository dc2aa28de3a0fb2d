//! Zhang's closed-form initialisation ("A Flexible New Technique for Camera Calibration",
//! Z. Zhang, 2000, section 3.1 and appendix B): the image of the absolute conic
//! `B = K⁻ᵀ K⁻¹` from two constraints per homography, with zero skew as a third row; then each
//! view's pose from `K⁻¹ H = λ [r₁ r₂ t]`.

use monocle_camera::Intrinsics;
use nalgebra::{Matrix3, Rotation3, SMatrix, Vector3};

use crate::CalibError;

/// A view's `camera_from_board`: rotation and translation (metres).
pub type BoardPose = (Rotation3<f64>, Vector3<f64>);

/// Intrinsics and per-view poses (`camera_from_board`) from the homographies.
#[derive(Debug, Clone)]
pub struct ZhangInit {
    /// fx, fy, cx, cy (skew taken as zero).
    pub intrinsics: Intrinsics,
    /// Per view, the rotation and translation of `camera_from_board`.
    pub poses: Vec<BoardPose>,
}

/// `v_ij` of Zhang's equation (8), from columns `i` and `j` of `h`.
fn v(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (a, b) = (h.column(i), h.column(j));
    [
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ]
}

/// Zhang's closed form for homographies `board plane (metres) → pixels`. `size` (width,
/// height) conditions the system: pixels are centred and scaled to about ±1 first.
pub fn zhang_intrinsics(
    homographies: &[Matrix3<f64>],
    size: (u32, u32),
) -> Result<ZhangInit, CalibError> {
    if homographies.len() < 2 {
        return Err(CalibError::TooFewViews {
            found: homographies.len(),
            needed: 2,
            hint: "show the board in more views".into(),
        });
    }
    let (cx0, cy0) = (size.0 as f64 / 2.0, size.1 as f64 / 2.0);
    let s = cx0.max(cy0);
    let n = Matrix3::new(
        1.0 / s,
        0.0,
        -cx0 / s,
        0.0,
        1.0 / s,
        -cy0 / s,
        0.0,
        0.0,
        1.0,
    );
    let hs: Vec<Matrix3<f64>> = homographies
        .iter()
        .map(|h| {
            let m = n * h;
            m / m.column(0).norm().max(m.column(1).norm())
        })
        .collect();
    let mut vtv = SMatrix::<f64, 6, 6>::zeros();
    let mut add = |row: [f64; 6]| {
        let r = nalgebra::RowSVector::<f64, 6>::from_row_slice(&row);
        vtv += r.transpose() * r;
    };
    for h in &hs {
        let v12 = v(h, 0, 1);
        let (v11, v22) = (v(h, 0, 0), v(h, 1, 1));
        add(v12);
        add(std::array::from_fn(|k| v11[k] - v22[k]));
    }
    add([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let eig = nalgebra::SymmetricEigen::new(vtv);
    let mut order: Vec<usize> = (0..6).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (smallest, next, largest) = (
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        eig.eigenvalues[order[5]],
    );
    // A second (near) null vector: B is not determined (every board parallel to the others).
    if next <= 1e-9 * largest || next < 1.5 * smallest.max(0.0) {
        return Err(CalibError::Degenerate(
            "the board has (nearly) the same orientation in every view: tilt it by 20-45° in different directions".into(),
        ));
    }
    let b = eig.eigenvectors.column(order[0]);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let degenerate = || {
        CalibError::Degenerate(
            "Zhang's closed form has no real solution (views too alike, or the corners are wrong)"
                .into(),
        )
    };
    if den.abs() < 1e-300 || b11.abs() < 1e-300 {
        return Err(degenerate());
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return Err(degenerate());
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let u0 = -b13 * alpha2 / lambda;
    let intrinsics = Intrinsics::new(alpha * s, beta * s, u0 * s + cx0, v0 * s + cy0)
        .map_err(|e| CalibError::Degenerate(e.to_string()))?;
    let poses = poses_from_homographies(&intrinsics, homographies)?;
    Ok(ZhangInit { intrinsics, poses })
}

/// Each view's `camera_from_board` from its homography and the intrinsics:
/// `K⁻¹ H = λ [r₁ r₂ t]`, the rotation made orthonormal (Zhang's appendix C).
pub fn poses_from_homographies(
    intrinsics: &Intrinsics,
    homographies: &[Matrix3<f64>],
) -> Result<Vec<BoardPose>, CalibError> {
    let k_inv = intrinsics
        .matrix()
        .try_inverse()
        .ok_or_else(|| CalibError::Degenerate("singular intrinsics".into()))?;
    let poses = homographies
        .iter()
        .map(|h| {
            let m = k_inv * h;
            let mut lambda = 1.0 / m.column(0).norm();
            if (m.column(2) * lambda).z < 0.0 {
                lambda = -lambda;
            }
            let r1 = m.column(0) * lambda;
            let r2 = m.column(1) * lambda;
            let r3 = r1.cross(&r2);
            let t = m.column(2) * lambda;
            let r = Matrix3::from_columns(&[r1, r2, r3]);
            // The nearest rotation (Zhang's appendix C).
            let svd = r.svd(true, true);
            let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
            let mut rot = u * vt;
            if rot.determinant() < 0.0 {
                rot = -rot;
            }
            (Rotation3::from_matrix_unchecked(rot), t.into_owned())
        })
        .collect();
    Ok(poses)
}
