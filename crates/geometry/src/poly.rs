//! Real roots of small polynomials. Coefficients are in increasing degree: `c[0] + c[1] x + …`.

use nalgebra::DMatrix;

/// Product of two polynomials.
pub(crate) fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// `a + s b`, padding the shorter.
pub(crate) fn add_scaled(a: &[f64], s: f64, b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        out[i] += x;
    }
    for (i, y) in b.iter().enumerate() {
        out[i] += s * y;
    }
    out
}

pub(crate) fn eval(c: &[f64], x: f64) -> (f64, f64) {
    // Horner for the value and the derivative.
    let (mut v, mut d) = (0.0, 0.0);
    for &k in c.iter().rev() {
        d = d * x + v;
        v = v * x + k;
    }
    (v, d)
}

/// The real roots of `c`, from the eigenvalues of its companion matrix, each polished by
/// Newton steps. Leading coefficients negligible against the largest are dropped.
pub(crate) fn real_roots(c: &[f64]) -> Vec<f64> {
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale > 0.0) || c.iter().any(|v| !v.is_finite()) {
        return Vec::new();
    }
    let mut deg = c.len() - 1;
    while deg > 0 && c[deg].abs() <= 1e-14 * scale {
        deg -= 1;
    }
    match deg {
        0 => Vec::new(),
        1 => vec![-c[0] / c[1]],
        2 => {
            // The quadratic formula, in its cancellation-free form.
            let (a, b, cc) = (c[2], c[1], c[0]);
            let disc = b * b - 4.0 * a * cc;
            if disc < 0.0 {
                return Vec::new();
            }
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            let mut r = vec![q / a];
            if q != 0.0 {
                r.push(cc / q);
            }
            r.sort_by(f64::total_cmp);
            r
        }
        3 => cubic_roots(&c[..=3]),
        4 => quartic_roots(&c[..=4]),
        _ => {
            let lead = c[deg];
            let m = DMatrix::<f64>::from_fn(deg, deg, |i, j| companion_entry(c, lead, deg, i, j));
            let eig = m.complex_eigenvalues();
            let mut roots: Vec<f64> = eig
                .iter()
                .filter(|z| z.im.abs() <= 1e-6 * (1.0 + z.re.abs()))
                .map(|z| polish(&c[..=deg], z.re))
                .collect();
            roots.sort_by(f64::total_cmp);
            roots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + a.abs()));
            roots
        }
    }
}

/// Entry (i, j) of the companion matrix of the monic `c / lead` of degree `deg`.
fn companion_entry(c: &[f64], lead: f64, deg: usize, i: usize, j: usize) -> f64 {
    if j == deg - 1 {
        -c[i] / lead
    } else if i == j + 1 {
        1.0
    } else {
        0.0
    }
}

/// Real roots of a cubic or quartic from a stack-allocated companion matrix.
macro_rules! companion_roots_fn {
    ($name:ident, $d:literal) => {
        fn $name(c: &[f64]) -> Vec<f64> {
            let lead = c[$d];
            let m = nalgebra::SMatrix::<f64, $d, $d>::from_fn(|i, j| {
                companion_entry(c, lead, $d, i, j)
            });
            let eig = m.complex_eigenvalues();
            let mut roots: Vec<f64> = eig
                .iter()
                .filter(|z| z.im.abs() <= 1e-6 * (1.0 + z.re.abs()))
                .map(|z| polish(c, z.re))
                .collect();
            roots.sort_by(f64::total_cmp);
            roots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + a.abs()));
            roots
        }
    };
}
companion_roots_fn!(cubic_roots, 3);
companion_roots_fn!(quartic_roots, 4);

fn polish(c: &[f64], mut x: f64) -> f64 {
    for _ in 0..8 {
        let (v, d) = eval(c, x);
        if d == 0.0 || !v.is_finite() {
            break;
        }
        let step = v / d;
        let next = x - step;
        if !next.is_finite() {
            break;
        }
        // Keep a step only if it does not make the residual worse.
        if eval(c, next).0.abs() > v.abs() {
            break;
        }
        x = next;
        if step.abs() <= 1e-16 * (1.0 + x.abs()) {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartic_roots() {
        // (x − 1)(x + 2)(x − 3)(x² + 1) has three real roots.
        let p = mul(
            &mul(&mul(&[-1.0, 1.0], &[2.0, 1.0]), &[-3.0, 1.0]),
            &[1.0, 0.0, 1.0],
        );
        let r = real_roots(&p);
        assert_eq!(r.len(), 3);
        for (a, b) in r.iter().zip([-2.0, 1.0, 3.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        assert_eq!(real_roots(&[1.0, 0.0, 1.0]), Vec::<f64>::new());
        assert_eq!(real_roots(&[2.0, 4.0, 0.0]), vec![-0.5]);
        assert!(real_roots(&[f64::NAN, 1.0]).is_empty());
    }
}
