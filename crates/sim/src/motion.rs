use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use monocle_geometry::WorldFromCamera;
use nalgebra::{Rotation3, Vector3};
use rand::RngExt;

/// The named camera motions of the simulator (frame rate 10 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Car-like: 0.5 m per frame forward, with alternating 80° turns every 100 frames.
    Forward,
    /// Like the VAMR parking sequence: 0.1 m per frame to the right, looking ahead.
    Sideways,
    /// Pure yaw about the camera centre, 0.8° per frame.
    Rotation,
    /// Forward at 0.4 m per frame, stopping for 20 frames out of every 80.
    StopAndGo,
    /// A walking hand-held camera: 0.08 m per frame with sway and shake.
    Handheld,
    /// A closed circuit (a rounded rectangle, four 90° right turns) driven twice at 0.5 m per
    /// frame, so its length is a quarter metre per frame (2 000 frames: a 500 m circuit). Over
    /// the last tenth of the first lap the car moves 1 m to the left and keeps there, so a
    /// revisit sees the places again from nearby, not from the very same poses.
    Loop,
}

impl Motion {
    /// Every motion, in a fixed order.
    pub const ALL: [Motion; 6] = [
        Motion::Forward,
        Motion::Sideways,
        Motion::Rotation,
        Motion::StopAndGo,
        Motion::Handheld,
        Motion::Loop,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Motion::Forward => "forward",
            Motion::Sideways => "sideways",
            Motion::Rotation => "rotation",
            Motion::StopAndGo => "stop-and-go",
            Motion::Handheld => "handheld",
            Motion::Loop => "loop",
        }
    }
}

impl fmt::Display for Motion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Motion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_named(s, &Motion::ALL, |m| m.name(), "motion")
    }
}

/// The entry of `all` whose `name` is `s`, or an error listing the names.
pub(crate) fn parse_named<T: Copy>(
    s: &str,
    all: &[T],
    name: impl Fn(T) -> &'static str,
    what: &str,
) -> Result<T, String> {
    all.iter().copied().find(|v| name(*v) == s).ok_or_else(|| {
        let names: Vec<_> = all.iter().map(|v| name(*v)).collect();
        format!("unknown {what} '{s}': expected one of {}", names.join(", "))
    })
}

/// `3t² − 2t³` on [0, 1], clamped.
fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Yaw about the camera's y axis (down): positive turns towards +x (right).
fn yaw(psi: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), psi)
}

/// Heading and speed for a car-like path: returns positions by integrating the heading.
fn drive(
    frames: usize,
    heading: impl Fn(f64) -> f64,
    speed: impl Fn(f64) -> f64,
) -> Vec<WorldFromCamera> {
    let mut p = Vector3::zeros();
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        let t = i as f64;
        out.push(WorldFromCamera::from_parts(yaw(heading(t)), p));
        // Midpoint rule on the heading between frames i and i+1.
        let mid = heading(t + 0.5);
        p += Vector3::new(mid.sin(), 0.0, mid.cos()) * speed(t + 0.5);
    }
    out
}

/// Heading of the forward motion: straight for 50 frames, an 80° turn over 40, straight for
/// 10; turns alternate left and right.
fn forward_heading(t: f64) -> f64 {
    let turn = 80f64.to_radians();
    let period = 100.0;
    let k = (t / period).floor();
    let phase = t - k * period;
    let mut psi = 0.0;
    for j in 0..k as i64 {
        psi += if j % 2 == 0 { turn } else { -turn };
    }
    let sign = if (k as i64) % 2 == 0 { 1.0 } else { -1.0 };
    psi + sign * turn * smoothstep((phase - 50.0) / 40.0)
}

/// Metres per frame of the loop drive.
const LOOP_STEP: f64 = 0.5;
/// The second lap's offset to the left of the first, metres.
const LOOP_SECOND_LAP_OFFSET: f64 = 1.0;

/// The loop drive: a rounded rectangle of length `frames × LOOP_STEP / 2`, driven twice from
/// the middle of a long side. Positions are closed-form in the arc length (no integration),
/// so the circuit closes exactly.
fn loop_drive(frames: usize) -> Vec<WorldFromCamera> {
    let length = (frames as f64 * LOOP_STEP / 2.0).max(1e-3);
    let circuit = Circuit::rounded_rectangle(length);
    (0..frames)
        .map(|i| {
            let s = i as f64 * LOOP_STEP;
            let (p, psi) = circuit.at(s % length);
            // Left of the heading (sin ψ, 0, cos ψ), with y down: (−cos ψ, 0, sin ψ).
            let ramp = smoothstep((s - 0.9 * length) / (0.1 * length));
            let left = Vector3::new(-psi.cos(), 0.0, psi.sin());
            let p = p + left * (LOOP_SECOND_LAP_OFFSET * ramp);
            WorldFromCamera::from_parts(yaw(psi), p)
        })
        .collect()
}

/// A closed path of straights and right-turning arcs, by arc length.
struct Circuit {
    /// Per segment: length, and the turn radius (`None`: a straight).
    segments: Vec<(f64, Option<f64>)>,
    /// Where the drive starts along the first segment.
    start: f64,
}

impl Circuit {
    /// A rounded rectangle of total length `length`: long sides 1.6 times the short ones,
    /// corner radius min(12 m, length / 12).
    fn rounded_rectangle(length: f64) -> Self {
        let radius = (length / 12.0).min(12.0);
        let straights = length - 2.0 * PI * radius;
        let (long, short) = (straights / 2.0 / 2.6 * 1.6, straights / 2.0 / 2.6);
        let corner = (PI / 2.0 * radius, Some(radius));
        Self {
            segments: vec![
                (long, None),
                corner,
                (short, None),
                corner,
                (long, None),
                corner,
                (short, None),
                corner,
            ],
            start: long / 2.0,
        }
    }

    /// Position and heading at arc length `s` from the start (one lap: `0..length`).
    fn at(&self, s: f64) -> (Vector3<f64>, f64) {
        let dir = |psi: f64| Vector3::new(psi.sin(), 0.0, psi.cos());
        let mut remaining = s + self.start;
        let (mut p, mut psi) = (-dir(0.0) * self.start, 0.0);
        for &(len, radius) in self.segments.iter().cycle().take(2 * self.segments.len()) {
            let ds = remaining.min(len);
            match radius {
                None => p += dir(psi) * ds,
                Some(r) => {
                    // A right turn (ψ grows) about the centre r to the right of the heading:
                    // the position is centre − r (cos ψ, 0, −sin ψ).
                    let right = |psi: f64| Vector3::new(psi.cos(), 0.0, -psi.sin());
                    let centre = p + right(psi) * r;
                    psi += ds / r;
                    p = centre - right(psi) * r;
                }
            }
            remaining -= ds;
            if remaining <= 0.0 {
                break;
            }
        }
        (p, psi)
    }
}

/// Speed factor of stop-and-go: in each 80-frame cycle, a 5-frame ramp down at 45, stopped
/// from 50 to 70, a ramp up to 75.
fn stop_and_go_speed(t: f64) -> f64 {
    let phase = t % 80.0;
    if phase < 45.0 {
        1.0
    } else if phase < 50.0 {
        1.0 - smoothstep((phase - 45.0) / 5.0)
    } else if phase < 70.0 {
        0.0
    } else {
        smoothstep((phase - 70.0) / 5.0)
    }
}

/// Sum of sinusoids with random phases, zero at t = 0.
fn shake(rng: &mut impl RngExt, amplitude: f64, freqs: &[f64]) -> impl Fn(f64) -> f64 {
    let phases: Vec<f64> = freqs
        .iter()
        .map(|_| rng.random_range(0.0..2.0 * PI))
        .collect();
    let freqs = freqs.to_vec();
    move |t| {
        freqs
            .iter()
            .zip(&phases)
            .map(|(f, ph)| {
                ((2.0 * PI * f * t + ph).sin() - ph.sin()) * amplitude / freqs.len() as f64
            })
            .sum()
    }
}

/// The camera-to-world poses of `frames` frames of a motion; the first is the identity
/// (world = first camera). `rng` draws the hand-held shake.
pub fn trajectory(motion: Motion, frames: usize, rng: &mut impl RngExt) -> Vec<WorldFromCamera> {
    match motion {
        Motion::Forward => drive(frames, forward_heading, |_| 0.5),
        Motion::StopAndGo => drive(
            frames,
            |t| 0.25 * (t / 120.0 * PI).sin(),
            |t| 0.4 * stop_and_go_speed(t),
        ),
        Motion::Sideways => (0..frames)
            .map(|i| {
                WorldFromCamera::from_parts(
                    Rotation3::identity(),
                    Vector3::new(0.1 * i as f64, 0.0, 0.0),
                )
            })
            .collect(),
        Motion::Rotation => (0..frames)
            .map(|i| {
                WorldFromCamera::from_parts(yaw((0.8 * i as f64).to_radians()), Vector3::zeros())
            })
            .collect(),
        Motion::Handheld => {
            // Seconds at 10 Hz.
            let roll = shake(rng, 1.2f64.to_radians(), &[0.7, 1.9, 3.1]);
            let pitch = shake(rng, 1.5f64.to_radians(), &[0.9, 2.3, 4.1]);
            let jitter_yaw = shake(rng, 1.0f64.to_radians(), &[1.1, 2.9]);
            let bob = shake(rng, 0.03, &[1.8, 3.6]);
            let sway = shake(rng, 0.02, &[0.9, 2.2]);
            let base = drive(
                frames,
                |t| 12f64.to_radians() * (t / 90.0 * PI).sin(),
                |_| 0.08,
            );
            base.iter()
                .enumerate()
                .map(|(i, b)| {
                    let s = i as f64 / 10.0;
                    let r = b.rotation()
                        * Rotation3::from_euler_angles(pitch(s), jitter_yaw(s), roll(s));
                    let t = b.translation() + b.rotation() * Vector3::new(sway(s), bob(s), 0.0);
                    WorldFromCamera::from_parts(r, t)
                })
                .collect()
        }
        Motion::Loop => loop_drive(frames),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The loop closes: a lap brings the camera back to where it started, 1 m to the left on
    /// the second lap, heading one full turn on; the path turns right four times per lap.
    #[test]
    fn the_loop_is_driven_twice_around_one_circuit() {
        for frames in [200, 2000] {
            let poses = loop_drive(frames);
            let lap = frames / 2;
            let start = poses[0].centre();
            let revisit = poses[lap].centre();
            assert!(((revisit - start).norm() - 1.0).abs() < 1e-9, "{frames}");
            // The heading advanced by 2π (the rotation is back to the start's).
            assert!(poses[lap].rotation().angle_to(poses[0].rotation()) < 1e-9);
            let half = poses[lap / 2].centre();
            assert!((half - start).norm() > 0.2 * frames as f64 * LOOP_STEP / 2.0 / PI);
            // Every step is 0.5 m on the first lap.
            for (i, w) in poses[..lap * 9 / 10].windows(2).enumerate() {
                let step = (w[1].centre() - w[0].centre()).norm();
                assert!((step - LOOP_STEP).abs() < 0.01, "{frames} {i}: {step}");
            }
        }
        assert!(poses_are_finite(&loop_drive(7)));
    }

    fn poses_are_finite(poses: &[WorldFromCamera]) -> bool {
        poses
            .iter()
            .all(|p| p.translation().iter().all(|v| v.is_finite()))
    }

    #[test]
    fn every_motion_starts_at_the_identity_and_moves_as_named() {
        for m in Motion::ALL {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let poses = trajectory(m, 200, &mut rng);
            assert_eq!(poses.len(), 200);
            assert!(poses[0].translation().norm() < 1e-12, "{m}");
            assert!(poses[0].rotation().angle() < 1e-12, "{m}");
            let path: f64 = poses
                .windows(2)
                .map(|w| (w[1].centre() - w[0].centre()).norm())
                .sum();
            match m {
                Motion::Rotation => assert!(path < 1e-9 && poses[199].rotation().angle() > 2.0),
                Motion::Sideways => assert!((poses[199].translation().x - 19.9).abs() < 1e-9),
                Motion::Forward => assert!(path > 95.0 && path < 105.0),
                Motion::StopAndGo => {
                    let still = poses
                        .windows(2)
                        .filter(|w| (w[1].centre() - w[0].centre()).norm() < 1e-6)
                        .count();
                    assert!(still >= 30, "{still} stationary steps");
                }
                Motion::Handheld => assert!(path > 10.0),
                // The second lap, 1 m outside the first, is 2π m longer in its turns.
                Motion::Loop => assert!(path > 99.0 && path < 107.0, "{path}"),
            }
        }
        assert_eq!("loop".parse::<Motion>().unwrap(), Motion::Loop);
        assert_eq!("stop-and-go".parse::<Motion>().unwrap(), Motion::StopAndGo);
        assert!("fly".parse::<Motion>().is_err());
    }
}
