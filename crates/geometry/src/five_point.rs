//! The 5-point essential-matrix solver (Stewénius, Engels & Nistér 2006, "Recent developments
//! on direct relative orientation", ISPRS J.): up to 10 essential matrices from 5 bearing pairs.
//!
//! `E = x X + y Y + z Z + W` spans the null space of the five epipolar constraints. The cubic
//! constraints `det E = 0` and `2 E Eᵀ E − tr(E Eᵀ) E = 0` give 10 equations in the 20
//! monomials of degree ≤ 3 in (x, y, z). Gauss–Jordan elimination expresses the 10 cubic
//! monomials in the 10 of degree ≤ 2, which is the basis of the quotient ring; the action
//! matrix of multiplication by x then has the basis monomials at each solution as an
//! eigenvector, with eigenvalue x.

use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};

use crate::error::{check_bearings, GeometryError};

/// Exponents of the 20 monomials: the 10 cubics (eliminated), then the basis
/// [x², xy, xz, y², yz, z², x, y, z, 1].
const MONOMIALS: [(u8, u8, u8); 20] = [
    (3, 0, 0),
    (2, 1, 0),
    (2, 0, 1),
    (1, 2, 0),
    (1, 1, 1),
    (1, 0, 2),
    (0, 3, 0),
    (0, 2, 1),
    (0, 1, 2),
    (0, 0, 3),
    (2, 0, 0),
    (1, 1, 0),
    (1, 0, 1),
    (0, 2, 0),
    (0, 1, 1),
    (0, 0, 2),
    (1, 0, 0),
    (0, 1, 0),
    (0, 0, 1),
    (0, 0, 0),
];

/// A polynomial of degree ≤ 3 in (x, y, z), coefficients in [`MONOMIALS`] order.
type Poly = [f64; 20];

/// `PRODUCT[i][j]`: the index of monomial i times monomial j (255 when the degree exceeds 3,
/// which the constraints never produce), computed at compile time.
const PRODUCT: [[u8; 20]; 20] = {
    let mut table = [[255u8; 20]; 20];
    let mut i = 0;
    while i < 20 {
        let mut j = 0;
        while j < 20 {
            let (a, b) = (MONOMIALS[i], MONOMIALS[j]);
            let e = (a.0 + b.0, a.1 + b.1, a.2 + b.2);
            let mut k = 0;
            while k < 20 {
                let m = MONOMIALS[k];
                if m.0 == e.0 && m.1 == e.1 && m.2 == e.2 {
                    table[i][j] = k as u8;
                }
                k += 1;
            }
            j += 1;
        }
        i += 1;
    }
    table
};

fn mul(a: &Poly, b: &Poly) -> Poly {
    let mut out = [0.0; 20];
    for (i, &ca) in a.iter().enumerate() {
        if ca == 0.0 {
            continue;
        }
        for (j, &cb) in b.iter().enumerate() {
            if cb == 0.0 {
                continue;
            }
            let k = PRODUCT[i][j];
            if k != 255 {
                out[k as usize] += ca * cb;
            }
        }
    }
    out
}

fn add(a: &Poly, b: &Poly, s: f64) -> Poly {
    std::array::from_fn(|k| a[k] + s * b[k])
}

/// Every essential matrix consistent with 5 bearing pairs (`f₂ᵀ E f₁ = 0`), each scaled to
/// unit Frobenius norm. Degenerate samples give an error; a sample with no real solution
/// gives an empty list.
pub fn essential_5pt(
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
) -> Result<Vec<Matrix3<f64>>, GeometryError> {
    check_bearings("essential_5pt", f1, f2, 5)?;
    // Null space of the 5x9 constraint matrix (padded to 9x9 so the SVD returns all of V).
    let mut a = SMatrix::<f64, 9, 9>::zeros();
    for k in 0..5 {
        let (p, q) = (f1[k].normalize(), f2[k].normalize());
        for c in 0..9 {
            a[(k, c)] = q[c / 3] * p[c % 3];
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t.ok_or(GeometryError::Degenerate(
        "SVD failed in the 5-point solver",
    ))?;
    let mut order: [usize; 9] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let s = &svd.singular_values;
    if s[order[4]] < 1e-10 * s[order[0]] {
        return Err(GeometryError::Degenerate(
            "the five correspondences are not independent",
        ));
    }
    let basis: [SVector<f64, 9>; 4] = std::array::from_fn(|k| v_t.row(order[5 + k]).transpose());
    // E_ij as linear polynomials x X + y Y + z Z + W.
    let e: [[Poly; 3]; 3] = std::array::from_fn(|r| {
        std::array::from_fn(|c| {
            let mut p = [0.0; 20];
            let i = 3 * r + c;
            p[16] = basis[0][i];
            p[17] = basis[1][i];
            p[18] = basis[2][i];
            p[19] = basis[3][i];
            p
        })
    });
    let mut rows: Vec<Poly> = Vec::with_capacity(10);
    // det E by cofactors along the first row.
    let minor = |a: usize, b: usize, c: usize, d: usize| {
        add(&mul(&e[1][a], &e[2][b]), &mul(&e[1][c], &e[2][d]), -1.0)
    };
    let det = add(
        &add(
            &mul(&e[0][0], &minor(1, 2, 2, 1)),
            &mul(&e[0][1], &minor(0, 2, 2, 0)),
            -1.0,
        ),
        &mul(&e[0][2], &minor(0, 1, 1, 0)),
        1.0,
    );
    rows.push(det);
    // 2 E Eᵀ E − tr(E Eᵀ) E.
    let eet: [[Poly; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            (0..3).fold([0.0; 20], |acc, k| add(&acc, &mul(&e[i][k], &e[j][k]), 1.0))
        })
    });
    let trace = add(&add(&eet[0][0], &eet[1][1], 1.0), &eet[2][2], 1.0);
    for (i, e_row) in e.iter().enumerate() {
        for (j, e_ij) in e_row.iter().enumerate() {
            let p = (0..3).fold([0.0; 20], |acc, k| {
                add(&acc, &mul(&eet[i][k], &e[k][j]), 2.0)
            });
            rows.push(add(&p, &mul(&trace, e_ij), -1.0));
        }
    }
    // Gauss–Jordan on the 10 cubic columns, with partial pivoting.
    let original = DMatrix::<f64>::from_fn(10, 20, |r, c| rows[r][c]);
    let mut m = original.clone();
    for col in 0..10 {
        let (pivot, value) = (col..10)
            .map(|r| (r, m[(r, col)].abs()))
            .fold((col, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if value < 1e-14 {
            return Err(GeometryError::Degenerate(
                "the 5-point elimination template is singular",
            ));
        }
        m.swap_rows(col, pivot);
        let inv = 1.0 / m[(col, col)];
        for c in col..20 {
            m[(col, c)] *= inv;
        }
        for r in 0..10 {
            if r != col {
                let f = m[(r, col)];
                if f != 0.0 {
                    for c in col..20 {
                        m[(r, c)] -= f * m[(col, c)];
                    }
                }
            }
        }
    }
    // Action matrix of multiplication by x on the basis [x², xy, xz, y², yz, z², x, y, z, 1]:
    // x·(x², xy, xz, y², yz, z²) are the cubics x³, x²y, x²z, xy², xyz, xz² (rows 0..6 of the
    // reduced system, cubic = −Σ R b); x·(x, y, z, 1) = x², xy, xz, x.
    let mut action = SMatrix::<f64, 10, 10>::zeros();
    for i in 0..6 {
        for j in 0..10 {
            action[(i, j)] = -m[(i, 10 + j)];
        }
    }
    action[(6, 0)] = 1.0;
    action[(7, 1)] = 1.0;
    action[(8, 2)] = 1.0;
    action[(9, 6)] = 1.0;
    let eigenvalues = action.complex_eigenvalues();
    let mut out = Vec::with_capacity(10);
    for lambda in eigenvalues.iter() {
        if lambda.im.abs() > 1e-8 * (1.0 + lambda.re.abs()) {
            continue;
        }
        let Some(b) = eigenvector(&action, lambda.re) else {
            continue;
        };
        if b[9].abs() < 1e-12 * b.norm() {
            continue;
        }
        let (x, y, z) = polish(&original, b[6] / b[9], b[7] / b[9], b[8] / b[9]);
        let v = basis[0] * x + basis[1] * y + basis[2] * z + basis[3];
        let em = Matrix3::from_row_slice(v.as_slice());
        let n = em.norm();
        if n > 0.0 && n.is_finite() {
            out.push(em / n);
        }
    }
    Ok(out)
}

/// An eigenvector for a real eigenvalue, by two steps of inverse iteration.
fn eigenvector(a: &SMatrix<f64, 10, 10>, lambda: f64) -> Option<SVector<f64, 10>> {
    let shift = lambda + 1e-10 * (1.0 + lambda.abs());
    let lu = (a - SMatrix::<f64, 10, 10>::identity() * shift).lu();
    let mut v = SVector::<f64, 10>::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    for _ in 0..3 {
        let w = lu.solve(&v)?;
        let n = w.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        v = w / n;
    }
    Some(v)
}

/// The 20 monomials at (x, y, z) and their partial derivatives.
fn monomials(x: f64, y: f64, z: f64) -> ([f64; 20], [[f64; 3]; 20]) {
    let pw = |v: f64, k: u8| v.powi(k as i32);
    let dpw = |v: f64, k: u8| {
        if k == 0 {
            0.0
        } else {
            k as f64 * v.powi(k as i32 - 1)
        }
    };
    let mut val = [0.0; 20];
    let mut der = [[0.0; 3]; 20];
    for (i, &(a, b, c)) in MONOMIALS.iter().enumerate() {
        val[i] = pw(x, a) * pw(y, b) * pw(z, c);
        der[i] = [
            dpw(x, a) * pw(y, b) * pw(z, c),
            pw(x, a) * dpw(y, b) * pw(z, c),
            pw(x, a) * pw(y, b) * dpw(z, c),
        ];
    }
    (val, der)
}

/// Gauss–Newton on the 10 original cubic equations: the eigenvector gives a solution to a
/// few digits less than machine precision; two steps recover them.
fn polish(m: &DMatrix<f64>, mut x: f64, mut y: f64, mut z: f64) -> (f64, f64, f64) {
    for _ in 0..2 {
        let (val, der) = monomials(x, y, z);
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtr = Vector3::<f64>::zeros();
        for r in 0..10 {
            let mut res = 0.0;
            let mut j = Vector3::zeros();
            for c in 0..20 {
                res += m[(r, c)] * val[c];
                j += Vector3::from(der[c]) * m[(r, c)];
            }
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let Some(step) = jtj.lu().solve(&jtr) else {
            break;
        };
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        x -= step.x;
        y -= step.y;
        z -= step.z;
    }
    (x, y, z)
}
