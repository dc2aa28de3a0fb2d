//! The BAL text format ("Bundle Adjustment in the Large", Agarwal et al. 2010):
//!
//! ```text
//! <cameras> <points> <observations>
//! <camera> <point> <x> <y>            one line per observation
//! <9 numbers per camera>              Rodrigues rotation (3), translation (3), f, k1, k2
//! <3 numbers per point>
//! ```
//!
//! BAL cameras look down −z: with `P = R X + t`, `p = −P_xy / P_z` and the pixel (origin at
//! the image centre) is `f (1 + k1 |p|² + k2 |p|⁴) p`.

use std::path::Path;

use monocle_camera::{CameraModel, Intrinsics};
use monocle_geometry::lie::so3_exp;
use monocle_geometry::CameraFromWorld;
use nalgebra::{Matrix2, Matrix2x3, Point2, Point3, UnitVector3, Vector3};

use crate::ba::{BundleProblem, Observation};

/// A BAL camera's intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalCamera {
    /// Focal length.
    pub f: f64,
    /// r² coefficient.
    pub k1: f64,
    /// r⁴ coefficient.
    pub k2: f64,
}

impl CameraModel for BalCamera {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z < -1e-9) {
            return None;
        }
        // m = −(x, y)/z; ∂m/∂P = −[1/z 0 −x/z²; 0 1/z −y/z²].
        let iz = 1.0 / p.z;
        let m = nalgebra::Vector2::new(-p.x * iz, -p.y * iz);
        let dm = Matrix2x3::new(-iz, 0.0, p.x * iz * iz, 0.0, -iz, p.y * iz * iz);
        let r2 = m.norm_squared();
        let d = 1.0 + r2 * (self.k1 + self.k2 * r2);
        let dd = self.k1 + 2.0 * self.k2 * r2;
        // ∂(f d m)/∂m = f (d I + 2 d'(r²) m mᵀ).
        let jd = (Matrix2::identity() * d + m * m.transpose() * (2.0 * dd)) * self.f;
        Some((Point2::from(m * (self.f * d)), jd * dm))
    }

    /// Inverts the radial factor by Newton on `ρ (1 + k1 ρ² + k2 ρ⁴) = |pixel| / f`; the
    /// bearing looks down −z.
    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        let md = pixel.coords / self.f;
        let target = md.norm();
        if !target.is_finite() {
            return None;
        }
        let mut rho = target;
        for _ in 0..20 {
            let r2 = rho * rho;
            let g = rho * (1.0 + r2 * (self.k1 + self.k2 * r2)) - target;
            let dg = 1.0 + r2 * (3.0 * self.k1 + 5.0 * self.k2 * r2);
            if !(dg > 0.0) {
                return None;
            }
            rho -= g / dg;
        }
        let m = if target > 0.0 {
            md * (rho / target)
        } else {
            md
        };
        Some(UnitVector3::new_normalize(Vector3::new(m.x, m.y, -1.0)))
    }

    fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            fx: self.f,
            fy: self.f,
            cx: 0.0,
            cy: 0.0,
        }
    }
}

/// A BAL problem: the bundle problem and each camera's intrinsics.
#[derive(Debug, Clone)]
pub struct BalProblem {
    /// Poses, points and observations.
    pub problem: BundleProblem,
    /// Intrinsics per camera.
    pub intrinsics: Vec<BalCamera>,
}

/// Errors reading a BAL file.
#[derive(Debug, thiserror::Error)]
pub enum BalError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Malformed content.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong, with the line.
        message: String,
    },
}

/// Reads a BAL problem.
pub fn read_bal(path: &Path) -> Result<BalProblem, BalError> {
    let text = std::fs::read_to_string(path).map_err(|e| BalError::File {
        path: path.display().to_string(),
        source: e,
    })?;
    parse_bal(&path.display().to_string(), &text)
}

/// The largest pixel coordinate a BAL observation may have (from the image centre): far
/// beyond any sensor, far below where squared residuals overflow.
pub const MAX_PIXEL: f64 = 1e6;

/// The largest focal length a BAL camera may have, pixels.
pub const MAX_FOCAL: f64 = 1e7;

/// The largest coordinate of a point or a camera translation.
pub const MAX_COORDINATE: f64 = 1e12;

/// Parses BAL text; `name` names the source in errors. Numbers no camera or scene has (an
/// observation of 1e308 px, a focal length of 0) are errors naming their line: the
/// adjustment's cost would be infinite or meaningless.
pub fn parse_bal(name: &str, text: &str) -> Result<BalProblem, BalError> {
    let err = |line: usize, m: String| BalError::Format {
        path: name.to_string(),
        message: format!("line {line}: {m}"),
    };
    let mut tokens = text
        .lines()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)));
    let mut last_line = 1;
    let mut next = |what: &str| -> Result<(usize, f64), BalError> {
        let (line, t) = tokens
            .next()
            .ok_or_else(|| err(last_line, format!("file ends before {what}")))?;
        last_line = line;
        let v: f64 = t
            .parse()
            .map_err(|_| err(line, format!("'{t}' is not a number ({what})")))?;
        if !v.is_finite() {
            return Err(err(line, format!("'{t}' is not finite ({what})")));
        }
        Ok((line, v))
    };
    let count = |v: (usize, f64), what: &str| -> Result<usize, BalError> {
        if v.1 < 0.0 || v.1.fract() != 0.0 {
            return Err(err(
                v.0,
                format!("{what} must be a non-negative integer, got {}", v.1),
            ));
        }
        if v.1 > u32::MAX as f64 {
            return Err(err(
                v.0,
                format!("{what} {} is too large (at most {})", v.1, u32::MAX),
            ));
        }
        Ok(v.1 as usize)
    };
    let nc = count(next("the camera count")?, "the camera count")?;
    let np = count(next("the point count")?, "the point count")?;
    let no = count(next("the observation count")?, "the observation count")?;
    // Reserve no more than the file can hold: a header's counts are only claims (a header of
    // 10⁹ cameras would otherwise reserve 96 GB before the first number is read).
    let numbers = text.split_whitespace().count();
    let reserve = |count: usize, per_item: usize| count.min(numbers / per_item);
    let mut observations = Vec::with_capacity(reserve(no, 4));
    for k in 0..no {
        let c = next("an observation's camera")?;
        let camera = count(c, "a camera index")?;
        let point = count(next("an observation's point")?, "a point index")?;
        if camera >= nc || point >= np {
            return Err(err(
                c.0,
                format!("observation {k} refers to camera {camera} / point {point} of {nc} / {np}"),
            ));
        }
        let ((lx, x), (ly, y)) = (next("an observation's x")?, next("an observation's y")?);
        for (line, v) in [(lx, x), (ly, y)] {
            if !(v.abs() <= MAX_PIXEL) {
                return Err(err(
                    line,
                    format!("observation {k}: {v:e} px is implausible (BAL pixels are measured from the image centre: at most ±{MAX_PIXEL:e})"),
                ));
            }
        }
        observations.push(Observation {
            camera,
            point,
            pixel: Point2::new(x, y),
        });
    }
    let mut cameras = Vec::with_capacity(reserve(nc, 9));
    let mut intrinsics = Vec::with_capacity(reserve(nc, 9));
    for _ in 0..nc {
        let mut v = [0.0; 9];
        let mut lines = [0; 9];
        for (x, l) in v.iter_mut().zip(&mut lines) {
            (*l, *x) = next("a camera's parameters")?;
        }
        let camera = cameras.len();
        if !(v[6] > 0.0 && v[6] <= MAX_FOCAL) {
            return Err(err(
                lines[6],
                format!("camera {camera}: focal length {} is not a camera's (positive, at most {MAX_FOCAL:e} px)", v[6]),
            ));
        }
        if let Some(i) = (3..6).find(|&i| !(v[i].abs() <= MAX_COORDINATE)) {
            return Err(err(
                lines[i],
                format!(
                    "camera {camera}: translation {:e} is implausible (beyond ±{MAX_COORDINATE:e})",
                    v[i]
                ),
            ));
        }
        cameras.push(CameraFromWorld::from_parts(
            so3_exp(&Vector3::new(v[0], v[1], v[2])),
            Vector3::new(v[3], v[4], v[5]),
        ));
        intrinsics.push(BalCamera {
            f: v[6],
            k1: v[7],
            k2: v[8],
        });
    }
    let mut points = Vec::with_capacity(reserve(np, 3));
    for _ in 0..np {
        let xyz = [next("a point")?, next("a point")?, next("a point")?];
        if let Some((line, v)) = xyz.iter().find(|(_, v)| !(v.abs() <= MAX_COORDINATE)) {
            return Err(err(
                *line,
                format!(
                    "point {}: coordinate {v:e} is implausible (beyond ±{MAX_COORDINATE:e})",
                    points.len()
                ),
            ));
        }
        points.push(Point3::new(xyz[0].1, xyz[1].1, xyz[2].1));
    }
    if let Some((line, t)) = tokens.next() {
        return Err(err(
            line,
            format!("'{t}': data after the last point (the header's counts are {nc} {np} {no})"),
        ));
    }
    Ok(BalProblem {
        problem: BundleProblem::new(cameras, points, observations),
        intrinsics,
    })
}

/// The BAL text of a problem.
pub fn bal_string(p: &BalProblem) -> String {
    use std::fmt::Write;
    let b = &p.problem;
    let mut s = format!(
        "{} {} {}\n",
        b.cameras.len(),
        b.points.len(),
        b.observations.len()
    );
    for o in &b.observations {
        let _ = writeln!(s, "{} {} {} {}", o.camera, o.point, o.pixel.x, o.pixel.y);
    }
    for (c, k) in b.cameras.iter().zip(&p.intrinsics) {
        let w = monocle_geometry::lie::so3_log(c.rotation());
        let t = c.translation();
        for v in [w.x, w.y, w.z, t.x, t.y, t.z, k.f, k.k1, k.k2] {
            let _ = writeln!(s, "{v}");
        }
    }
    for x in &b.points {
        let _ = writeln!(s, "{}\n{}\n{}", x.x, x.y, x.z);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{bundle_adjust_cameras, BaOptions, RobustLoss};

    #[test]
    fn implausible_numbers_are_errors_naming_the_line() {
        let problem = |obs_x: &str, f: &str, point: &str| {
            format!("1 1 1\n0 0 {obs_x} 2.0\n0\n0\n0\n0\n0\n-5\n{f}\n0\n0\n{point}\n0\n0\n")
        };
        parse_bal("p.txt", &problem("1.0", "500", "1")).unwrap();
        for (text, line, says) in [
            (problem("1e308", "500", "1"), 2, "implausible"),
            (problem("1.0", "0", "1"), 9, "focal length 0"),
            (problem("1.0", "-500", "1"), 9, "focal length -500"),
            (problem("1.0", "500", "1e300"), 12, "coordinate 1e300"),
        ] {
            let e = parse_bal("p.txt", &text).unwrap_err().to_string();
            assert!(
                e.contains(&format!("line {line}:")) && e.contains(says),
                "{e}"
            );
        }
    }

    #[test]
    fn unproject_inverts_project() {
        let cam = BalCamera {
            f: 500.0,
            k1: -0.1,
            k2: 0.02,
        };
        for p in [
            Point3::new(0.3, -0.2, -2.0),
            Point3::new(0.0, 0.0, -1.0),
            Point3::new(-1.0, 0.5, -3.0),
        ] {
            let px = cam.project(&p).unwrap();
            let b = cam.unproject(&px).unwrap();
            assert!((b.into_inner() - p.coords.normalize()).norm() < 1e-12);
        }
        assert!(cam.unproject(&Point2::new(f64::NAN, 0.0)).is_none());
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let cam = BalCamera {
            f: 500.0,
            k1: -0.1,
            k2: 0.02,
        };
        let p = Point3::new(0.3, -0.2, -2.0);
        let (_, j) = cam.project_with_jacobian(&p).unwrap();
        for a in 0..3 {
            let (mut q, mut r) = (p, p);
            q[a] += 1e-6;
            r[a] -= 1e-6;
            let fd = (cam.project_with_jacobian(&q).unwrap().0
                - cam.project_with_jacobian(&r).unwrap().0)
                / 2e-6;
            assert!((fd - j.column(a)).norm() < 1e-4, "axis {a}");
        }
        assert!(cam
            .project_with_jacobian(&Point3::new(0.0, 0.0, 1.0))
            .is_none());
    }

    /// A small synthetic BAL scene: cameras on a circle looking at points near the origin.
    fn scene() -> BalProblem {
        let mut cameras = Vec::new();
        let mut intrinsics = Vec::new();
        for i in 0..6 {
            let a = i as f64 * 0.15;
            // Camera centre on a circle of radius 10, looking at the origin along −z.
            let c = Vector3::new(10.0 * a.sin(), 0.5, 10.0 * a.cos());
            let z = c.normalize(); // −z points at the origin
            let x = Vector3::y().cross(&z).normalize();
            let y = z.cross(&x);
            let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
                x.transpose(),
                y.transpose(),
                z.transpose(),
            ]));
            cameras.push(CameraFromWorld::from_parts(r, -(r * c)));
            intrinsics.push(BalCamera {
                f: 800.0,
                k1: -0.05,
                k2: 0.001,
            });
        }
        let points: Vec<Point3<f64>> = (0..60)
            .map(|i| {
                Point3::new(
                    (i % 5) as f64 - 2.0,
                    (i / 5 % 4) as f64 - 1.5,
                    (i / 20) as f64 - 1.0,
                )
            })
            .collect();
        let mut observations = Vec::new();
        for (ci, (c, k)) in cameras.iter().zip(&intrinsics).enumerate() {
            for (pi, x) in points.iter().enumerate() {
                if let Some((px, _)) = k.project_with_jacobian(&c.transform_point(x)) {
                    observations.push(Observation {
                        camera: ci,
                        point: pi,
                        pixel: px,
                    });
                }
            }
        }
        BalProblem {
            problem: BundleProblem::new(cameras, points, observations),
            intrinsics,
        }
    }

    #[test]
    fn bal_round_trips_and_solves() {
        let s = scene();
        let text = bal_string(&s);
        let back = parse_bal("scene.bal", &text).unwrap();
        assert_eq!(back.problem.observations, s.problem.observations);
        assert_eq!(back.intrinsics, s.intrinsics);
        // Perturb the points and solve with the first two cameras fixed.
        let mut p = back.problem.clone();
        p.fixed_cameras = vec![true, true, false, false, false, false];
        for (j, x) in p.points.iter_mut().enumerate() {
            *x += Vector3::new(0.05 * ((j % 3) as f64 - 1.0), 0.03, -0.02);
        }
        let summary = bundle_adjust_cameras(
            &mut p,
            &back.intrinsics,
            &BaOptions {
                loss: RobustLoss::Squared,
                max_iterations: 50,
                ..BaOptions::default()
            },
        )
        .unwrap();
        assert!(
            summary.initial_rms > 1.0 && summary.final_rms < 1e-6,
            "{summary:?}"
        );
    }

    #[test]
    fn malformed_files_name_the_line() {
        let e = parse_bal("a.bal", "1 1 1\n0 5 1.0 2.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.bal") && e.contains("line 2") && e.contains("point 5"),
            "{e}"
        );
        let e = parse_bal("a.bal", "1 1 1\n0 0 1.0 x\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("'x'"), "{e}");
        let e = parse_bal("a.bal", "1 1 1\n0 0 1.0 2.0\n1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("file ends"), "{e}");
        assert!(parse_bal("a.bal", "-1 0 0").is_err());
        // Absurd counts end in "file ends", having reserved only what the file holds.
        let e = parse_bal("a.bal", "1000000000 1 1\n0 0 1.0 2.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("file ends"), "{e}");
        let e = parse_bal("a.bal", "4 30 10000000000\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("too large"), "{e}");
        // More data than the header claims: an error naming the first extra number.
        let one = "1 1 1\n0 0 1.0 2.0\n0 0 0 0 0 0 500 0 0\n0 0 1\n";
        assert!(parse_bal("a.bal", one).is_ok());
        let e = parse_bal("a.bal", &format!("{one}7\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 5") && e.contains("after the last point"),
            "{e}"
        );
    }
}
