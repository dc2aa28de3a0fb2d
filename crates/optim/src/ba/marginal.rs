//! Marginalisation: the prior that a camera and some points leave on the cameras they share
//! factors with, by the Schur complement of the linearised normal equations (the sliding
//! window of DSO, OKVIS and Basalt; Sibley, Matthies and Sukhatme, "Sliding window filter
//! with application to planetary landing", 2010).

use nalgebra::{DMatrix, DVector};

use super::*;

/// Marginalises camera `camera` and the points `points` out of `problem` at its current
/// estimate, every camera taken as a variable (the fixed flags are ignored). The factors
/// removed are every observation of those points and `problem.prior`; observations by
/// `camera` of other points are dropped, not marginalised (they stay out of the prior, so that
/// nothing is counted twice). Returns the prior on the other cameras those factors touch, or
/// `None` when there is none; points seen fewer than twice carry no information on the
/// cameras and are skipped.
pub fn marginalise<P: CameraModel + Sync>(
    problem: &BundleProblem,
    projector: &P,
    loss: &RobustLoss,
    camera: usize,
    points: &[usize],
) -> Result<Option<PosePrior>, OptimError> {
    validate(problem, &BaOptions::default())?;
    if camera >= problem.cameras.len() || points.iter().any(|&j| j >= problem.points.len()) {
        return Err(OptimError::InvalidProblem(format!(
            "marginalising camera {camera} and points up to {:?} of {} / {}",
            points.iter().max(),
            problem.cameras.len(),
            problem.points.len()
        )));
    }
    let mut chosen = vec![false; problem.points.len()];
    for &j in points {
        chosen[j] = true;
    }
    // The observations of each chosen point, and the cameras involved, numbered locally.
    let mut of_point: Vec<Vec<usize>> = vec![Vec::new(); problem.points.len()];
    for (k, ob) in problem.observations.iter().enumerate() {
        if chosen[ob.point] {
            of_point[ob.point].push(k);
        }
    }
    let mut local: Vec<Option<usize>> = vec![None; problem.cameras.len()];
    let mut cameras = Vec::new();
    let mut number = |c: usize, cameras: &mut Vec<usize>| {
        if local[c].is_none() {
            local[c] = Some(cameras.len());
            cameras.push(c);
        }
    };
    number(camera, &mut cameras);
    for &j in points {
        if of_point[j].len() >= 2 {
            for &k in &of_point[j] {
                number(problem.observations[k].camera, &mut cameras);
            }
        }
    }
    if let Some(prior) = &problem.prior {
        for &c in &prior.cameras {
            number(c, &mut cameras);
        }
    }
    let m = cameras.len();
    let mut h = DMatrix::<f64>::zeros(6 * m, 6 * m);
    let mut b = DVector::<f64>::zeros(6 * m);
    // Only the observations of the chosen points are linearised.
    let needed: Vec<usize> = points
        .iter()
        .filter(|&&j| of_point[j].len() >= 2)
        .flat_map(|&j| of_point[j].iter().copied())
        .collect();
    let sub = BundleProblem {
        cameras: problem.cameras.clone(),
        points: problem.points.clone(),
        observations: needed.iter().map(|&k| problem.observations[k]).collect(),
        fixed_cameras: vec![],
        fixed_points: vec![],
        prior: None,
    };
    let mut lin = vec![Linearised::default(); needed.len()];
    linearise(&sub, std::slice::from_ref(projector), loss, &mut lin);

    // Each point: its observations' blocks, then the point Schur-complemented out. The points
    // are visited in the order `needed` lists their observations.
    let mut wk: Vec<(usize, Matrix6x3)> = Vec::new();
    let mut offset = 0;
    for &j in points {
        let obs = &of_point[j];
        if obs.len() < 2 {
            continue;
        }
        let point_lin = &lin[offset..offset + obs.len()];
        offset += obs.len();
        let mut v = Matrix3::<f64>::zeros();
        let mut gp = Vector3::<f64>::zeros();
        wk.clear();
        for (&k, l) in obs.iter().zip(point_lin) {
            if !l.valid {
                continue;
            }
            let a = local[problem.observations[k].camera].expect("numbered");
            let wjc = l.jc.transpose() * l.w;
            add_block(&mut h, a, a, &(wjc * l.jc));
            add_rows(&mut b, a, &(wjc * l.r));
            let wjp = l.jp.transpose() * l.w;
            v += wjp * l.jp;
            gp += wjp * l.r;
            wk.push((a, wjc * l.jp));
        }
        let Some(vinv) = damp(&v, 0.0).try_inverse() else {
            continue;
        };
        for &(a, wa) in &wk {
            add_rows(&mut b, a, &(-(wa * vinv * gp)));
            for &(c, wc) in &wk {
                add_block(&mut h, a, c, &(-(wa * vinv * wc.transpose())));
            }
        }
    }
    if let Some(prior) = &problem.prior {
        let g = prior.half_gradient(&problem.cameras);
        for (k, &ck) in prior.cameras.iter().enumerate() {
            let a = local[ck].expect("numbered");
            add_rows(&mut b, a, &g.fixed_rows::<6>(6 * k).into_owned());
            for (l, &cl) in prior.cameras.iter().enumerate() {
                let c = local[cl].expect("numbered");
                add_block(&mut h, a, c, &prior.block(k, l));
            }
        }
    }
    if m == 1 {
        return Ok(None);
    }
    // The camera (local 0) out: H_rr − H_r0 H_00⁻¹ H_0r, b_r − H_r0 H_00⁻¹ b_0.
    let n = 6 * (m - 1);
    let h00: Matrix6<f64> = h.fixed_view::<6, 6>(0, 0).into_owned();
    let scale = (h00.trace() / 6.0).abs().max(1e-300);
    let h00inv = (h00 + Matrix6::identity() * (1e-9 * scale))
        .try_inverse()
        .ok_or_else(|| OptimError::InvalidProblem("singular camera to marginalise".into()))?;
    let hr0 = h.view((6, 0), (n, 6)).into_owned();
    let k = &hr0 * h00inv;
    let mut information = h.view((6, 6), (n, n)).into_owned() - &k * hr0.transpose();
    let gradient = b.rows(6, n).into_owned() - &k * b.fixed_rows::<6>(0);
    information = (&information + information.transpose()) * 0.5;
    let rest: Vec<usize> = cameras[1..].to_vec();
    Ok(Some(PosePrior {
        means: rest.iter().map(|&c| problem.cameras[c]).collect(),
        cameras: rest,
        information,
        gradient,
    }))
}

fn add_block(h: &mut DMatrix<f64>, a: usize, c: usize, m: &Matrix6<f64>) {
    let mut view = h.fixed_view_mut::<6, 6>(6 * a, 6 * c);
    view += m;
}

fn add_rows(b: &mut DVector<f64>, a: usize, v: &Vector6<f64>) {
    let mut view = b.fixed_rows_mut::<6>(6 * a);
    view += v;
}
