//! The extended Kalman filter: a ground vehicle's planar pose and the log-scale of the visual
//! odometry, `x = [px, py, θ, λ]`, visual units × e^λ = metres.
//!
//! Each frame step is predicted with the visual increment (its shape and heading are what a
//! VO measures well) scaled by e^λ, and updated with the odometry increment (distance driven
//! and heading change), which relates the poses before and after the step. That relation is
//! handled by stochastic cloning: the pose before the step is copied into the state for the
//! update and dropped after it (Roumeliotis and Burdick, "Stochastic cloning: a generalized
//! framework for processing relative state measurements", ICRA 2002). The distance update is
//! what observes λ; through the covariance built by the prediction it corrects the step's
//! position too.

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2};

use crate::planar::{rot2, rot2_derivative, wrap_angle};
use crate::{FusionConfig, OdometryStep};

type Vector4 = SVector<f64, 4>;
type Matrix4 = SMatrix<f64, 4, 4>;
type Vector7 = SVector<f64, 7>;
type Matrix7 = SMatrix<f64, 7, 7>;

/// The visual odometry over one frame step, in the vehicle frame at its start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisualStep {
    /// Planar displacement of the camera (visual units).
    pub displacement: Vector2<f64>,
    /// Heading change (radians).
    pub yaw: f64,
}

/// What drove a frame step of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepSource {
    /// The visual increment, corrected by the odometry.
    Fused,
    /// The visual increment alone (an odometry gap).
    Vision,
    /// The odometry alone (no scale yet, or no visual increment).
    Odometry,
    /// Neither: the pose is held.
    Held,
}

/// The filter.
#[derive(Debug, Clone)]
pub struct ScaleEkf {
    x: Vector4,
    p: Matrix4,
    /// The camera's planar position in the vehicle frame (the lever arm).
    lever: Vector2<f64>,
    scale_ready: bool,
    /// Distances driven by odometry and by vision since the scale was last unknown.
    init_sums: (f64, f64),
}

impl ScaleEkf {
    /// A filter at the origin with heading 0 (the world is the vehicle's first pose), its scale
    /// not yet known; `lever` is the camera's planar position in the vehicle frame.
    pub fn new(lever: Vector2<f64>) -> Self {
        Self {
            x: Vector4::zeros(),
            p: Matrix4::zeros(),
            lever,
            scale_ready: false,
            init_sums: (0.0, 0.0),
        }
    }

    /// `[px, py, θ, λ]`.
    pub fn state(&self) -> Vector4 {
        self.x
    }

    /// The covariance of the state.
    pub fn covariance(&self) -> Matrix4 {
        self.p
    }

    /// The scale (metres per visual unit) and the standard deviation of its log, once known.
    pub fn scale(&self) -> Option<(f64, f64)> {
        self.scale_ready
            .then(|| (self.x[3].exp(), self.p[(3, 3)].max(0.0).sqrt()))
    }

    /// The log-scale λ and its variance, once known.
    pub fn log_scale(&self) -> Option<(f64, f64)> {
        self.scale_ready
            .then(|| (self.x[3], self.p[(3, 3)].max(0.0)))
    }

    /// Fixes the log-scale to `lambda` with variance `var`, uncorrelated with the pose (a
    /// smoothed scale from another pass).
    pub fn pin_log_scale(&mut self, lambda: f64, var: f64) {
        self.x[3] = lambda;
        for k in 0..3 {
            self.p[(k, 3)] = 0.0;
            self.p[(3, k)] = 0.0;
        }
        self.p[(3, 3)] = var;
        self.scale_ready = true;
    }

    /// Forgets the scale: the VO re-initialised with a new one. Until `init_distance` more is
    /// driven, the filter coasts on odometry.
    pub fn reset_scale(&mut self) {
        self.scale_ready = false;
        self.init_sums = (0.0, 0.0);
    }

    /// Advances over one frame step.
    pub fn step(
        &mut self,
        visual: Option<VisualStep>,
        odometry: Option<OdometryStep>,
        config: &FusionConfig,
    ) -> StepSource {
        if !self.scale_ready {
            if let (Some(v), Some(o)) = (visual, odometry) {
                self.init_sums.0 += o.distance.abs();
                self.init_sums.1 += v.displacement.norm();
                let (d, u) = self.init_sums;
                if d >= config.init_distance && u > 0.0 {
                    // λ from the ratio of the distances, with a prior as wide as both noises.
                    self.x[3] = (d / u).ln();
                    let sigma = config.distance_noise + config.vision_translation_noise;
                    for k in 0..3 {
                        self.p[(k, 3)] = 0.0;
                        self.p[(3, k)] = 0.0;
                    }
                    self.p[(3, 3)] = sigma * sigma;
                    self.scale_ready = true;
                }
            }
        }
        match (visual, odometry) {
            (Some(v), o) if self.scale_ready => {
                self.fuse(&v, o.as_ref(), config);
                if o.is_some() {
                    StepSource::Fused
                } else {
                    StepSource::Vision
                }
            }
            (v, Some(o)) => {
                self.dead_reckon(&o, v.map(|v| v.yaw), config);
                StepSource::Odometry
            }
            _ => StepSource::Held,
        }
    }

    /// Prediction with the visual step (cloning the pose first), then the odometry update.
    fn fuse(&mut self, v: &VisualStep, o: Option<&OdometryStep>, config: &FusionConfig) {
        // The augmented state [x; pose before the step] and its covariance.
        let mut xa = Vector7::zeros();
        xa.fixed_rows_mut::<4>(0).copy_from(&self.x);
        xa.fixed_rows_mut::<3>(4)
            .copy_from(&self.x.fixed_rows::<3>(0));
        let mut pa = Matrix7::zeros();
        pa.fixed_view_mut::<4, 4>(0, 0).copy_from(&self.p);
        pa.fixed_view_mut::<4, 3>(0, 4)
            .copy_from(&self.p.fixed_view::<4, 3>(0, 0));
        pa.fixed_view_mut::<3, 4>(4, 0)
            .copy_from(&self.p.fixed_view::<3, 4>(0, 0));
        pa.fixed_view_mut::<3, 3>(4, 4)
            .copy_from(&self.p.fixed_view::<3, 3>(0, 0));

        // Prediction: c' = c + e^λ R(θ) δ for the camera, p = c − R(θ) t for the vehicle.
        let (theta, lambda) = (self.x[2], self.x[3]);
        let s = lambda.exp();
        let t = self.lever;
        let step = s * rot2(theta) * v.displacement;
        let new_theta = theta + v.yaw;
        let p_new = self.x.fixed_rows::<2>(0) + rot2(theta) * t + step - rot2(new_theta) * t;
        let mut f = Matrix7::identity();
        let d_theta = rot2_derivative(theta) * t + s * rot2_derivative(theta) * v.displacement
            - rot2_derivative(new_theta) * t;
        f.fixed_view_mut::<2, 1>(0, 2).copy_from(&d_theta);
        f.fixed_view_mut::<2, 1>(0, 3).copy_from(&step);
        let moved = step.norm();
        let sigma_t = config.vision_translation_noise * moved;
        let sigma_r = config.vision_rotation_noise_deg.to_radians();
        let lever_turn = -rot2_derivative(new_theta) * t;
        let mut q = Matrix7::zeros();
        q.fixed_view_mut::<3, 3>(0, 0).copy_from(&pose_noise(
            &(Matrix2::identity() * sigma_t * sigma_t),
            &lever_turn,
            sigma_r,
        ));
        q[(3, 3)] = config.scale_walk * config.scale_walk * moved;
        xa[0] = p_new.x;
        xa[1] = p_new.y;
        xa[2] = new_theta;
        pa = f * pa * f.transpose() + q;

        if let Some(o) = o {
            update_with_odometry(&mut xa, &mut pa, o, config);
        }
        self.x = xa.fixed_rows::<4>(0).into_owned();
        let p = pa.fixed_view::<4, 4>(0, 0).into_owned();
        self.p = (p + p.transpose()) * 0.5;
    }

    /// Prediction with the odometry alone (the heading change from the odometry, else from
    /// vision, else none).
    fn dead_reckon(&mut self, o: &OdometryStep, visual_yaw: Option<f64>, config: &FusionConfig) {
        let (sigma_d, sigma_yaw) = odometry_sigmas(o, config);
        let (yaw, sigma_yaw) = match (o.yaw, visual_yaw) {
            (Some(y), _) => (y, sigma_yaw),
            (None, Some(y)) => (y, config.vision_rotation_noise_deg.to_radians()),
            (None, None) => (0.0, sigma_yaw.max(0.1)),
        };
        let heading = self.x[2] + 0.5 * yaw;
        let along = Vector2::new(heading.cos(), heading.sin());
        let across = Vector2::new(-heading.sin(), heading.cos());
        self.x[0] += o.distance * along.x;
        self.x[1] += o.distance * along.y;
        self.x[2] += yaw;
        let mut f = Matrix4::identity();
        f.fixed_view_mut::<2, 1>(0, 2)
            .copy_from(&(o.distance * across));
        // Noise of the inputs: distance along the heading, heading change (half of which turns
        // the step).
        let g_d = along;
        let g_y = 0.5 * o.distance * across;
        let mut q = Matrix4::zeros();
        q.fixed_view_mut::<3, 3>(0, 0).copy_from(&pose_noise(
            &(g_d * g_d.transpose() * sigma_d * sigma_d),
            &g_y,
            sigma_yaw,
        ));
        if self.scale_ready {
            q[(3, 3)] = config.scale_walk * config.scale_walk * o.distance.abs();
        }
        let p = f * self.p * f.transpose() + q;
        self.p = (p + p.transpose()) * 0.5;
    }
}

/// The process noise of the pose `[px, py, θ]` for a step whose position noise is `position`
/// and whose heading noise `σ` also moves the position along `turn` (`∂p'/∂Δθ`): `G Σ Gᵀ`
/// with `G = [[I, turn], [0, 1]]` and `Σ = diag(position, σ²)`.
fn pose_noise(position: &Matrix2<f64>, turn: &Vector2<f64>, sigma: f64) -> Matrix3<f64> {
    let s2 = sigma * sigma;
    let mut q = Matrix3::zeros();
    q.fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&(position + turn * turn.transpose() * s2));
    q.fixed_view_mut::<2, 1>(0, 2).copy_from(&(turn * s2));
    q.fixed_view_mut::<1, 2>(2, 0)
        .copy_from(&(turn.transpose() * s2));
    q[(2, 2)] = s2;
    q
}

/// The standard deviations of an odometry step's distance and heading change.
fn odometry_sigmas(o: &OdometryStep, config: &FusionConfig) -> (f64, f64) {
    let d = o.distance.abs();
    let sigma_d = config.distance_noise * d + config.distance_floor;
    let (rw, drift) = (
        config.yaw_noise_deg.to_radians(),
        config.yaw_drift_deg_per_m.to_radians() * d,
    );
    (sigma_d, (rw * rw + drift * drift).sqrt())
}

/// The EKF update of the augmented state with the odometry between the clone (rows 4..7) and
/// the current pose (rows 0..3): the distance between them (negative when the step points
/// backwards of the mean heading: reversing), and the heading change when the log has one.
/// Joseph form.
fn update_with_odometry(
    xa: &mut Vector7,
    pa: &mut Matrix7,
    o: &OdometryStep,
    config: &FusionConfig,
) {
    let (sigma_d, sigma_yaw) = odometry_sigmas(o, config);
    let mean = 0.5 * (xa[2] + xa[6]);
    let along = Vector2::new(mean.cos(), mean.sin());
    let dp = Vector2::new(xa[0] - xa[4], xa[1] - xa[5]);
    // The signed chord: its gradient is the unit step (the mean heading for a null step).
    let sign = if along.dot(&dp) < 0.0 { -1.0 } else { 1.0 };
    let chord = dp.norm();
    let unit = if chord > 1e-12 {
        dp * (sign / chord)
    } else {
        along
    };
    let rows = if o.yaw.is_some() { 2 } else { 1 };
    let mut h = nalgebra::DMatrix::<f64>::zeros(rows, 7);
    let mut innovation = nalgebra::DVector::<f64>::zeros(rows);
    let mut r = nalgebra::DMatrix::<f64>::zeros(rows, rows);
    h[(0, 0)] = unit.x;
    h[(0, 1)] = unit.y;
    h[(0, 4)] = -unit.x;
    h[(0, 5)] = -unit.y;
    innovation[0] = o.distance - sign * chord;
    r[(0, 0)] = sigma_d * sigma_d;
    if let Some(yaw) = o.yaw {
        h[(1, 2)] = 1.0;
        h[(1, 6)] = -1.0;
        innovation[1] = wrap_angle(yaw - (xa[2] - xa[6]));
        r[(1, 1)] = sigma_yaw * sigma_yaw;
    }
    let pa_d = nalgebra::DMatrix::from_column_slice(7, 7, pa.as_slice());
    let s = &h * &pa_d * h.transpose() + &r;
    let Some(s_inv) = s.try_inverse() else {
        return;
    };
    let k = &pa_d * h.transpose() * s_inv;
    let dx = &k * innovation;
    for i in 0..7 {
        xa[i] += dx[i];
    }
    let i_kh = nalgebra::DMatrix::<f64>::identity(7, 7) - &k * &h;
    let joseph = &i_kh * &pa_d * i_kh.transpose() + &k * r * k.transpose();
    pa.copy_from_slice(joseph.as_slice());
}
