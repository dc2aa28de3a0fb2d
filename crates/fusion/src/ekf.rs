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

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::planar::{rot2, rot2_derivative, wrap_angle, Planar};
use crate::{FusionConfig, OdometryStep};

type Vector4 = SVector<f64, 4>;
type Matrix4 = SMatrix<f64, 4, 4>;
type Vector7 = SVector<f64, 7>;
type Matrix7 = SMatrix<f64, 7, 7>;
type Matrix4x3 = SMatrix<f64, 4, 3>;

/// The gate on a gap's relative pose: its squared Mahalanobis distance from the prediction, a
/// chi-square with 3 degrees of freedom, beyond 30 (a tail probability of about 10⁻⁶) is not
/// used. Not the usual 99.9 % quantile (16.3): the filter's noise is white per step, so over
/// the hundreds of steps of a long gap it understates the VO's errors, which are correlated
/// in time, and a relative pose a few sigma off is still information (parking's 30 % gap
/// scores up to 14 with simulated odometry). What the gate is for gives hundreds or thousands: an
/// odometry that restarted from its origin, a log of another drive.
const GAP_GATE_CHI2_3DOF: f64 = 30.0;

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
    /// The pose at the start of an odometry gap, while the gap is bridged.
    gap: Option<GapClone>,
}

/// The vehicle's pose at the start of an odometry gap, kept in the state (stochastic cloning
/// over many steps) so that the odometry's relative pose across the gap can update the state
/// when the log resumes, with the covariance the odometry's per-step noise would have summed
/// to over the steps the filter predicted through the gap.
#[derive(Debug, Clone)]
struct GapClone {
    /// `[px, py, θ]` at the gap's start.
    pose: Vector3<f64>,
    /// Its covariance.
    pose_cov: Matrix3<f64>,
    /// `Cov(x, pose)`: carried through each prediction as `F · cross`.
    cross: Matrix4x3,
    /// The covariance of the odometry's error since the gap's start, `[r, φ, b]`: its relative
    /// position `r` and heading `φ` (in the frame of the pose at the start), and the heading
    /// drift per metre `b`, one constant over the gap (unequal wheels), accumulated step by
    /// step.
    odometry_cov: Matrix4,
}

/// What became of a gap's bridging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GapBridge {
    /// The relative pose updated the state; its squared Mahalanobis distance.
    Applied(f64),
    /// Farther from the prediction than the gate (an odometry reset, a jump): not used.
    Rejected(f64),
    /// No gap was open, or a step inside it had no visual increment or a new scale.
    Unavailable,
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
            gap: None,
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
        if let Some(gap) = self.gap.as_mut() {
            gap.cross.row_mut(3).fill(0.0);
        }
    }

    /// Forgets the scale: the VO re-initialised with a new one. Until `init_distance` more is
    /// driven, the filter coasts on odometry.
    pub fn reset_scale(&mut self) {
        self.scale_ready = false;
        self.init_sums = (0.0, 0.0);
        self.gap = None;
    }

    /// Starts bridging an odometry gap at the current frame: clones the pose, so that
    /// [`Self::close_gap`] can apply the odometry's relative pose across the gap. Only while
    /// the scale is known (the steps through the gap are then predicted by vision).
    pub fn open_gap(&mut self, config: &FusionConfig) {
        let drift = config.yaw_drift_deg_per_m.to_radians();
        self.gap = self.scale_ready.then(|| GapClone {
            pose: self.x.fixed_rows::<3>(0).into_owned(),
            pose_cov: self.p.fixed_view::<3, 3>(0, 0).into_owned(),
            cross: self.p.fixed_view::<4, 3>(0, 0).into_owned(),
            odometry_cov: Matrix4::from_diagonal(&Vector4::new(0.0, 0.0, 0.0, drift * drift)),
        });
    }

    /// Ends the gap opened by [`Self::open_gap`] with the odometry's `motion` across it (the
    /// vehicle's pose now in its pose at the gap's start): an EKF update of the state and the
    /// clone with that relative pose, `h = [R(−θ_c)(p − p_c), θ − θ_c]`, whose covariance is
    /// the odometry's noise integrated over the gap's predicted steps: the distance noise and
    /// the heading random walk of each step, and the heading drift as one rate over the whole
    /// gap (its per-step share, added independently, would shrink with the square root of the
    /// steps), plus what the mounting's uncertainty (`mounting_sigma`) does over the gap's
    /// turn. Gated at the chi-square tail of 10⁻⁶ ([`GAP_GATE_CHI2_3DOF`]).
    pub fn close_gap(&mut self, motion: &Planar, config: &FusionConfig) -> GapBridge {
        let Some(gap) = self.gap.take() else {
            return GapBridge::Unavailable;
        };
        let (mut xa, pa) = augmented(&self.x, &self.p, &gap.pose, &gap.cross, &gap.pose_cov);

        let theta_c = gap.pose[2];
        let dp = Vector2::new(self.x[0] - gap.pose[0], self.x[1] - gap.pose[1]);
        let back = rot2(-theta_c);
        let predicted = back * dp;
        // ∂(R(−θ_c) dp)/∂θ_c = −rot2'(−θ_c) dp.
        let d_theta_c = -rot2_derivative(-theta_c) * dp;
        let mut h = SMatrix::<f64, 3, 7>::zeros();
        h.fixed_view_mut::<2, 2>(0, 0).copy_from(&back);
        h.fixed_view_mut::<2, 2>(0, 4).copy_from(&(-back));
        h.fixed_view_mut::<2, 1>(0, 6).copy_from(&d_theta_c);
        h[(2, 2)] = 1.0;
        h[(2, 6)] = -1.0;
        let innovation = Vector3::new(
            motion.translation.x - predicted.x,
            motion.translation.y - predicted.y,
            wrap_angle(motion.yaw - (self.x[2] - theta_c)),
        );
        let mut r = gap.odometry_cov.fixed_view::<3, 3>(0, 0).into_owned();
        // The lever arm known to σ_l: the odometry's point and the filter's differ by a lever
        // error δl, which moves the relative position by (R(Δθ) − I) δl.
        let turn = rot2(motion.yaw) - Matrix2::identity();
        let lever = turn * turn.transpose() * (config.mounting_sigma * config.mounting_sigma);
        let block = r.fixed_view::<2, 2>(0, 0) + lever;
        r.fixed_view_mut::<2, 2>(0, 0).copy_from(&block);
        let s = h * pa * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return GapBridge::Unavailable;
        };
        let chi2 = (innovation.transpose() * s_inv * innovation)[0];
        if !(chi2 <= GAP_GATE_CHI2_3DOF) {
            return GapBridge::Rejected(chi2);
        }
        let k = pa * h.transpose() * s_inv;
        xa += k * innovation;
        let i_kh = Matrix7::identity() - k * h;
        let joseph = i_kh * pa * i_kh.transpose() + k * r * k.transpose();
        self.x = xa.fixed_rows::<4>(0).into_owned();
        let p = joseph.fixed_view::<4, 4>(0, 0).into_owned();
        self.p = (p + p.transpose()) * 0.5;
        GapBridge::Applied(chi2)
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
                self.gap = None;
                self.dead_reckon(&o, v.map(|v| v.yaw), config);
                StepSource::Odometry
            }
            _ => {
                // A step the filter cannot predict: a gap across it cannot be bridged.
                self.gap = None;
                StepSource::Held
            }
        }
    }

    /// Prediction with the visual step (cloning the pose first), then the odometry update.
    fn fuse(&mut self, v: &VisualStep, o: Option<&OdometryStep>, config: &FusionConfig) {
        // The augmented state [x; pose before the step] and its covariance.
        let (mut xa, mut pa) = augmented(
            &self.x,
            &self.p,
            &self.x.fixed_rows::<3>(0).into_owned(),
            &self.p.fixed_view::<4, 3>(0, 0).into_owned(),
            &self.p.fixed_view::<3, 3>(0, 0).into_owned(),
        );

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
        if let Some(gap) = self.gap.as_mut() {
            if o.is_none() {
                let f4 = f.fixed_view::<4, 4>(0, 0).into_owned();
                gap.cross = f4 * gap.cross;
                let vehicle_step = Vector2::new(p_new.x - self.x[0], p_new.y - self.x[1]);
                gap.accumulate(vehicle_step, theta, v.yaw, config);
            } else {
                // Odometry inside an open gap: the gap was not one.
                self.gap = None;
            }
        }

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

impl GapClone {
    /// Adds one predicted step (the vehicle's displacement `step` in the world, from heading
    /// `theta`, turning by `yaw`) to the odometry's error covariance: the odometry integrates
    /// `r' = r + d u(ψ)`, `φ' = φ + Δθ` with `ψ = φ + Δθ/2` (as its log does), and its heading
    /// change errs by `n + b |d|` (random walk `n`, drift rate `b`), so over `[r, φ, b]`
    /// `Σ' = F Σ Fᵀ + G diag(σ_d², σ_n²) Gᵀ` with
    /// `F = [[I, d u⊥(ψ), d|d|/2 u⊥(ψ)], [0, 1, |d|], [0, 0, 1]]` and
    /// `G = [[u(ψ), d/2 u⊥(ψ)], [0, 1], [0, 0]]`.
    fn accumulate(&mut self, step: Vector2<f64>, theta: f64, yaw: f64, config: &FusionConfig) {
        let heading = theta + 0.5 * yaw;
        let along_w = Vector2::new(heading.cos(), heading.sin());
        let d = step.norm().copysign(along_w.dot(&step));
        let sigma_d = config.distance_noise * d.abs() + config.distance_floor;
        let sigma_n = config.yaw_noise_deg.to_radians();
        let psi = heading - self.pose[2];
        let (along, across) = (
            Vector2::new(psi.cos(), psi.sin()),
            Vector2::new(-psi.sin(), psi.cos()),
        );
        let mut f = Matrix4::identity();
        f.fixed_view_mut::<2, 1>(0, 2).copy_from(&(d * across));
        // The drift grows with the distance driven, either way.
        f.fixed_view_mut::<2, 1>(0, 3)
            .copy_from(&(0.5 * d * d.abs() * across));
        f[(2, 3)] = d.abs();
        let mut g = SMatrix::<f64, 4, 2>::zeros();
        g.fixed_view_mut::<2, 1>(0, 0).copy_from(&along);
        g.fixed_view_mut::<2, 1>(0, 1)
            .copy_from(&(0.5 * d * across));
        g[(2, 1)] = 1.0;
        let q = Matrix2::new(sigma_d * sigma_d, 0.0, 0.0, sigma_n * sigma_n);
        let cov = f * self.odometry_cov * f.transpose() + g * q * g.transpose();
        self.odometry_cov = (cov + cov.transpose()) * 0.5;
    }
}

/// The state `x` (covariance `p`) augmented with a cloned pose `[px, py, θ]` (covariance
/// `clone_cov`, `Cov(x, clone) = cross`): `[x; clone]` and its 7x7 covariance.
fn augmented(
    x: &Vector4,
    p: &Matrix4,
    clone: &Vector3<f64>,
    cross: &Matrix4x3,
    clone_cov: &Matrix3<f64>,
) -> (Vector7, Matrix7) {
    let mut xa = Vector7::zeros();
    xa.fixed_rows_mut::<4>(0).copy_from(x);
    xa.fixed_rows_mut::<3>(4).copy_from(clone);
    let mut pa = Matrix7::zeros();
    pa.fixed_view_mut::<4, 4>(0, 0).copy_from(p);
    pa.fixed_view_mut::<4, 3>(0, 4).copy_from(cross);
    pa.fixed_view_mut::<3, 4>(4, 0)
        .copy_from(&cross.transpose());
    pa.fixed_view_mut::<3, 3>(4, 4).copy_from(clone_cov);
    (xa, pa)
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
