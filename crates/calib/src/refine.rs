//! Levenberg–Marquardt on the reprojection error of every corner of every view, over the
//! intrinsics, the distortion and each view's pose (`camera_from_board`). The normal equations
//! are reduced to the camera's parameters by the Schur complement of the per-view 6x6 blocks,
//! as in bundle adjustment (Triggs et al., "Bundle Adjustment — A Modern Synthesis", 2000,
//! section 6.1); the camera's columns of the Jacobian are central differences through the
//! `monocle-camera` model, the poses' are analytic.

use monocle_camera::{Camera, CameraModel, Distortion, Intrinsics};
use monocle_geometry::lie::so3_exp;
use monocle_optim::RobustLoss;
use nalgebra::{
    DMatrix, DVector, Matrix2x3, Matrix3, Matrix6, Point2, Point3, Rotation3, Vector3, Vector6,
};

use crate::model_kind::CameraModelKind;
use crate::CalibError;

/// What is refined: the camera's parameters and each view's pose.
#[derive(Debug, Clone)]
pub(crate) struct Params {
    pub kind: CameraModelKind,
    pub size: (u32, u32),
    /// fx, fy, cx, cy, then the model's distortion coefficients (radial-tangential: k3 only
    /// when fitted, else 0).
    pub camera: Vec<f64>,
    pub poses: Vec<(Rotation3<f64>, Vector3<f64>)>,
}

impl Params {
    pub fn build_camera(&self) -> Result<Camera, CalibError> {
        camera_of(self.kind, self.size, &self.camera)
    }
}

/// The camera of a parameter vector.
pub(crate) fn camera_of(
    kind: CameraModelKind,
    size: (u32, u32),
    p: &[f64],
) -> Result<Camera, CalibError> {
    let k = Intrinsics::new(p[0], p[1], p[2], p[3])
        .map_err(|e| CalibError::Degenerate(e.to_string()))?;
    let d = match kind {
        CameraModelKind::Pinhole => Distortion::None,
        CameraModelKind::RadialTangential => Distortion::RadialTangential {
            k1: p[4],
            k2: p[5],
            p1: p[6],
            p2: p[7],
            k3: p.get(8).copied().unwrap_or(0.0),
        },
        CameraModelKind::Fisheye => Distortion::KannalaBrandt {
            k1: p[4],
            k2: p[5],
            k3: p[6],
            k4: p[7],
        },
        CameraModelKind::VamrRadial => Distortion::VamrRadial { k1: p[4], k2: p[5] },
    };
    Camera::new(size.0, size.1, k, d).map_err(|e| CalibError::Degenerate(e.to_string()))
}

/// The finite-difference step of each camera parameter: relative to its natural scale (the
/// VAMR model's coefficients are on pixel radii, so their scale is 1/r², 1/r⁴).
fn steps(kind: CameraModelKind, size: (u32, u32), p: &[f64]) -> Vec<f64> {
    let r = 0.5 * ((size.0 as f64).powi(2) + (size.1 as f64).powi(2)).sqrt();
    p.iter()
        .enumerate()
        .map(|(i, v)| {
            let scale = match (kind, i) {
                (_, 0..=3) => v.abs().max(1.0),
                (CameraModelKind::VamrRadial, 4) => r.powi(-2),
                (CameraModelKind::VamrRadial, _) => r.powi(-4),
                _ => 1.0,
            };
            1e-6 * scale
        })
        .collect()
}

/// Per corner, whether it reprojects, and its residual.
fn residuals(
    camera: &Camera,
    params: &Params,
    board: &[Point3<f64>],
    views: &[&[Point2<f64>]],
    out: &mut Vec<[f64; 2]>,
) -> bool {
    out.clear();
    for ((r, t), obs) in params.poses.iter().zip(views) {
        for (p, o) in board.iter().zip(obs.iter()) {
            let pc = r * p + t;
            match camera.project(&pc) {
                Some(px) if pc.z > 0.0 => out.push([px.x - o.x, px.y - o.y]),
                _ => return false,
            }
        }
    }
    true
}

/// The normal equations JᵀWJ, JᵀWr in blocks: camera (cc), camera-pose (cp), pose (pp).
struct Normal {
    cc: DMatrix<f64>,
    gc: DVector<f64>,
    cp: Vec<DMatrix<f64>>,
    pp: Vec<Matrix6<f64>>,
    gp: Vec<Vector6<f64>>,
}

/// Builds [`Normal`] at `params` (whose residuals are `res`).
fn normal_equations(
    params: &Params,
    camera: &Camera,
    board: &[Point3<f64>],
    views: &[&[Point2<f64>]],
    res: &[[f64; 2]],
    loss: RobustLoss,
) -> Result<Normal, CalibError> {
    let nc = params.camera.len();
    let nv = params.poses.len();
    let (mut plus, mut minus) = (Vec::new(), Vec::new());
    // Camera columns of J, by central differences: jc[param][corner].
    let h = steps(params.kind, params.size, &params.camera);
    let mut jc: Vec<Vec<[f64; 2]>> = Vec::with_capacity(nc);
    for j in 0..nc {
        // Central where the model is valid on both sides, else one-sided.
        let side = |delta: f64, out: &mut Vec<[f64; 2]>| {
            let mut p = params.camera.clone();
            p[j] += delta;
            camera_of(params.kind, params.size, &p)
                .is_ok_and(|c| residuals(&c, params, board, views, out))
        };
        let (up, down) = (side(h[j], &mut plus), side(-h[j], &mut minus));
        let (a, b, span): (&[[f64; 2]], &[[f64; 2]], f64) = match (up, down) {
            (true, true) => (&plus, &minus, 2.0 * h[j]),
            (true, false) => (&plus, res, h[j]),
            (false, true) => (res, &minus, h[j]),
            (false, false) => {
                return Err(CalibError::Degenerate(
                    "the camera model leaves its valid range during refinement".into(),
                ))
            }
        };
        jc.push(
            a.iter()
                .zip(b)
                .map(|(a, b)| [(a[0] - b[0]) / span, (a[1] - b[1]) / span])
                .collect(),
        );
    }
    // Normal equations in blocks: camera (cc), camera-pose (cp), pose (pp).
    let mut cc = DMatrix::<f64>::zeros(nc, nc);
    let mut gc = DVector::<f64>::zeros(nc);
    let mut cp = vec![DMatrix::<f64>::zeros(nc, 6); nv];
    let mut pp = vec![Matrix6::<f64>::zeros(); nv];
    let mut gp = vec![Vector6::<f64>::zeros(); nv];
    let mut k = 0;
    for (v, ((r, t), obs)) in params.poses.iter().zip(views).enumerate() {
        for p in board.iter().take(obs.len()) {
            let pc = r * p + t;
            let (_, jp) = camera
                .project_with_jacobian(&pc)
                .ok_or_else(|| CalibError::Degenerate("a corner left the camera's view".into()))?;
            // ∂pc/∂(δω, δt) for pc = exp(δω) R p + t + δt: [-(R p)ₓ | I].
            let rp = r * p;
            let skew = Matrix3::new(0.0, -rp.z, rp.y, rp.z, 0.0, -rp.x, -rp.y, rp.x, 0.0);
            let jw: Matrix2x3<f64> = -jp * skew;
            let mut jpose = nalgebra::Matrix2x6::<f64>::zeros();
            jpose.fixed_view_mut::<2, 3>(0, 0).copy_from(&jw);
            jpose.fixed_view_mut::<2, 3>(0, 3).copy_from(&jp);
            let e = res[k];
            let w = loss.evaluate(e[0] * e[0] + e[1] * e[1]).1;
            let ev = nalgebra::Vector2::new(e[0], e[1]);
            pp[v] += w * jpose.transpose() * jpose;
            gp[v] += w * jpose.transpose() * ev;
            for a in 0..nc {
                let ja = nalgebra::Vector2::new(jc[a][k][0], jc[a][k][1]);
                gc[a] += w * ja.dot(&ev);
                for b in a..nc {
                    let jb = nalgebra::Vector2::new(jc[b][k][0], jc[b][k][1]);
                    cc[(a, b)] += w * ja.dot(&jb);
                }
                let row = w * ja.transpose() * jpose;
                for c in 0..6 {
                    cp[v][(a, c)] += row[c];
                }
            }
            k += 1;
        }
    }
    for a in 0..nc {
        for b in 0..a {
            cc[(a, b)] = cc[(b, a)];
        }
    }
    Ok(Normal { cc, gc, cp, pp, gp })
}

/// `(S, rhs, Hpp⁻¹ per view)`, see [`reduce`].
type Reduced = (DMatrix<f64>, DVector<f64>, Vec<Matrix6<f64>>);

/// The normal equations reduced to the camera's parameters by the Schur complement of the
/// per-view pose blocks, each block damped by `mu` (Marquardt's `μ diag`; 0 leaves them as
/// they are): the reduced matrix `S = Hcc − Σ Hcp Hpp⁻¹ Hpc`, its right-hand side
/// `−gc + Σ Hcp Hpp⁻¹ gp`, and each view's `Hpp⁻¹` for the back-substitution. The camera
/// block itself is not damped here.
fn reduce(n: &Normal, mu: f64) -> Result<Reduced, CalibError> {
    let mut s = n.cc.clone();
    let mut rhs = -n.gc.clone();
    let mut pp_inv = Vec::with_capacity(n.pp.len());
    for ((pp, cp), gp) in n.pp.iter().zip(&n.cp).zip(&n.gp) {
        let mut d = *pp;
        for i in 0..6 {
            d[(i, i)] += mu * pp[(i, i)].max(1e-9);
        }
        let inv = d
            .try_inverse()
            .ok_or_else(|| CalibError::Degenerate("a view's pose is not determined".into()))?;
        let cpi = cp * inv;
        s -= &cpi * cp.transpose();
        rhs += &cpi * gp;
        pp_inv.push(inv);
    }
    Ok((s, rhs, pp_inv))
}

/// The RMS reprojection error of one view at `pose` (`camera_from_board`) under `camera`; a
/// corner the camera cannot project counts 1000 px.
pub(crate) fn view_rms(
    camera: &Camera,
    board: &[Point3<f64>],
    view: &[Point2<f64>],
    (r, t): &(Rotation3<f64>, Vector3<f64>),
) -> f64 {
    let ss: f64 = board
        .iter()
        .zip(view)
        .map(|(p, o)| match camera.project(&(r * p + t)) {
            Some(px) => (px - o).norm_squared(),
            None => 1e6,
        })
        .sum();
    (ss / view.len() as f64).sqrt()
}

/// The result of a refinement.
#[derive(Debug, Clone)]
pub(crate) struct Refined {
    pub params: Params,
    /// Per view, the RMS reprojection error in pixels.
    pub view_rms: Vec<f64>,
    /// Over all corners.
    pub rms: f64,
    /// Standard deviation of each camera parameter (from the inverse of the reduced normal
    /// matrix scaled by the residual variance).
    pub camera_std: Vec<f64>,
}

/// Refines `params` against `views` (each the board's corners in one image, row by row).
pub(crate) fn refine(
    mut params: Params,
    board: &[Point3<f64>],
    views: &[&[Point2<f64>]],
    loss: RobustLoss,
    max_iterations: usize,
) -> Result<Refined, CalibError> {
    let nc = params.camera.len();
    let nv = params.poses.len();
    let mut res = Vec::new();
    let mut camera = params.build_camera()?;
    if !residuals(&camera, &params, board, views, &mut res) {
        return Err(CalibError::Degenerate(
            "the initial camera does not see every corner in front of it".into(),
        ));
    }
    let cost_of = |res: &[[f64; 2]]| -> f64 {
        res.iter()
            .map(|r| loss.evaluate(r[0] * r[0] + r[1] * r[1]).0)
            .sum()
    };
    let mut cost = cost_of(&res);
    let mut mu = 1e-4;
    let mut plus = Vec::new();

    for _ in 0..max_iterations {
        let n = normal_equations(&params, &camera, board, views, &res, loss)?;
        // Damped solve by the Schur complement on the camera block. Stop when no damping
        // gives a lower cost, or the step gained next to nothing.
        let mut stop = true;
        for _ in 0..12 {
            let (mut s, rhs, pp_inv) = reduce(&n, mu)?;
            for i in 0..nc {
                s[(i, i)] += mu * n.cc[(i, i)].max(1e-9);
            }
            let Some(chol) = s.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let dc = chol.solve(&rhs);
            let mut trial = params.clone();
            for i in 0..nc {
                trial.camera[i] += dc[i];
            }
            for (v, (r, t)) in trial.poses.iter_mut().enumerate() {
                let dp = pp_inv[v] * (-n.gp[v] - n.cp[v].transpose() * &dc);
                *r = so3_exp(&Vector3::new(dp[0], dp[1], dp[2])) * *r;
                *t += Vector3::new(dp[3], dp[4], dp[5]);
            }
            let new_camera = trial.build_camera();
            let improved = match &new_camera {
                Ok(c) if residuals(c, &trial, board, views, &mut plus) => {
                    let new_cost = cost_of(&plus);
                    (new_cost < cost).then_some(new_cost)
                }
                _ => None,
            };
            if let Some(new_cost) = improved {
                stop = (cost - new_cost) <= 1e-12 * cost.max(1e-300);
                params = trial;
                camera = new_camera.expect("checked above");
                std::mem::swap(&mut res, &mut plus);
                cost = new_cost;
                mu = (mu / 3.0).max(1e-12);
                break;
            }
            mu *= 4.0;
        }
        if stop {
            break;
        }
    }
    // Uncertainties from the undamped reduced normal matrix at the solution (infinite when a
    // view's pose or the camera is not determined).
    let n = normal_equations(&params, &camera, board, views, &res, RobustLoss::Squared)?;
    let s_inv = reduce(&n, 0.0)
        .ok()
        .and_then(|(s, _, _)| s.try_inverse())
        .unwrap_or_else(|| DMatrix::from_element(nc, nc, f64::INFINITY));
    let n_obs = res.len();
    let view_rms = views
        .iter()
        .zip(&params.poses)
        .map(|(v, pose)| view_rms(&camera, board, v, pose))
        .collect();
    let total: f64 = res.iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum();
    let dof = (2 * n_obs).saturating_sub(nc + 6 * nv).max(1);
    let sigma2 = total / dof as f64;
    let camera_std = (0..nc)
        .map(|i| (sigma2 * s_inv[(i, i)].max(0.0)).sqrt())
        .collect();
    Ok(Refined {
        params,
        view_rms,
        rms: (total / n_obs as f64).sqrt(),
        camera_std,
    })
}
