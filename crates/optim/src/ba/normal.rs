//! The robust cost, the linearisation of every observation and the normal equations
//! `[U W; Wᵀ V]` they add up to.

use super::*;

/// Robust cost of the current state, and the number of observations in the domain.
/// The projector of camera `i`: one shared by all, or one per camera.
#[inline]
pub(crate) fn projector_of<P: CameraModel>(projectors: &[P], i: usize) -> &P {
    if projectors.len() == 1 {
        &projectors[0]
    } else {
        &projectors[i]
    }
}

/// `terms` is scratch for the per-observation terms (summed in order).
pub(crate) fn cost<P: CameraModel + Sync>(
    p: &BundleProblem,
    projectors: &[P],
    loss: &RobustLoss,
    terms: &mut Vec<(f64, f64, usize)>,
) -> (f64, f64, usize) {
    p.observations
        .par_iter()
        .with_min_len(256)
        .map(|ob| {
            let x = p.cameras[ob.camera].transform_point(&p.points[ob.point]);
            match projector_of(projectors, ob.camera).project_with_jacobian(&x) {
                Some((px, _)) => {
                    let s = (px - ob.pixel).norm_squared();
                    (loss.evaluate(s).0, s, 1)
                }
                // Outside the domain: the cost of a gross outlier, so that the total stays
                // comparable between steps.
                None => (loss.evaluate(1e6).0, 0.0, 0),
            }
        })
        .collect_into_vec(terms);
    let (c, sq, n) = terms
        .iter()
        .fold((0.0, 0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    let prior = p.prior.as_ref().map_or(0.0, |prior| prior.cost(&p.cameras));
    (c + prior, sq, n)
}

pub(crate) fn linearise<P: CameraModel + Sync>(
    p: &BundleProblem,
    projectors: &[P],
    loss: &RobustLoss,
    out: &mut [Linearised],
) {
    out.par_iter_mut()
        .with_min_len(256)
        .zip(p.observations.par_iter())
        .for_each(|(l, ob)| {
            let cam = &p.cameras[ob.camera];
            let x = cam.transform_point(&p.points[ob.point]);
            *l = match projector_of(projectors, ob.camera).project_with_jacobian(&x) {
                Some((px, jpi)) => {
                    let r = px - ob.pixel;
                    let (_, w) = loss.evaluate(r.norm_squared());
                    let mut dp = SMatrix::<f64, 3, 6>::zeros();
                    dp.fixed_view_mut::<3, 3>(0, 0)
                        .copy_from(&(-skew(&x.coords)));
                    dp.fixed_view_mut::<3, 3>(0, 3)
                        .copy_from(&Matrix3::identity());
                    Linearised {
                        r,
                        jc: jpi * dp,
                        jp: jpi * cam.rotation().matrix(),
                        w,
                        valid: true,
                    }
                }
                None => Linearised::default(),
            };
        });
}

/// The accumulated (undamped) normal equations.
#[derive(Debug, Default)]
pub(crate) struct Normal {
    pub(crate) u: Vec<Matrix6<f64>>,
    pub(crate) gc: Vec<Vector6<f64>>,
    pub(crate) v: Vec<Matrix3<f64>>,
    pub(crate) gp: Vec<Vector3<f64>>,
    /// `w J_cᵀ J_p` per observation (zero for fixed cameras).
    pub(crate) wk: Vec<Matrix6x3>,
}

pub(crate) fn accumulate(p: &BundleProblem, s: &Structure, lin: &[Linearised], n: &mut Normal) {
    n.u.iter_mut().for_each(|m| *m = Matrix6::zeros());
    n.gc.iter_mut().for_each(|m| *m = Vector6::zeros());
    n.v.iter_mut().for_each(|m| *m = Matrix3::zeros());
    n.gp.iter_mut().for_each(|m| *m = Vector3::zeros());
    let fixed_point = |j: usize| p.fixed_points.get(j).copied().unwrap_or(false);
    for (k, (ob, l)) in p.observations.iter().zip(lin).enumerate() {
        n.wk[k] = Matrix6x3::zeros();
        if !l.valid {
            continue;
        }
        let wjc = l.jc.transpose() * l.w;
        if s.free[ob.camera].is_some() {
            n.u[ob.camera] += wjc * l.jc;
            n.gc[ob.camera] += wjc * l.r;
            if !fixed_point(ob.point) {
                n.wk[k] = wjc * l.jp;
            }
        }
        if !fixed_point(ob.point) {
            let wjp = l.jp.transpose() * l.w;
            n.v[ob.point] += wjp * l.jp;
            n.gp[ob.point] += wjp * l.r;
        }
    }
    // The prior's diagonal blocks and gradient (its off-diagonal blocks enter the reduced
    // system directly, `Structure::prior_blocks`).
    if let Some(prior) = &p.prior {
        let g = prior.half_gradient(&p.cameras);
        for (k, &c) in prior.cameras.iter().enumerate() {
            if s.free[c].is_some() {
                n.u[c] += prior.block(k, k);
                n.gc[c] += g.fixed_rows::<6>(6 * k);
            }
        }
    }
}
