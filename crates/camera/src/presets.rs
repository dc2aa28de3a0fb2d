//! Published calibrations of real cameras, one per distortion model: starting points for a
//! user's own camera of the same kind, and realistic fixtures for tests.

use crate::{Camera, Distortion, Intrinsics};

fn camera(width: u32, height: u32, k: [f64; 4], distortion: Distortion) -> Camera {
    let [fx, fy, cx, cy] = k;
    // The constants below are valid, so construction cannot fail.
    Camera::new(width, height, Intrinsics { fx, fy, cx, cy }, distortion)
        .expect("a published calibration is a valid camera")
}

/// EuRoC MAV `cam0` (752x480, radial-tangential), from the dataset's `sensor.yaml`.
pub fn euroc_cam0() -> Camera {
    camera(
        752,
        480,
        [458.654, 457.296, 367.215, 248.375],
        Distortion::RadialTangential {
            k1: -0.28340811,
            k2: 0.07395907,
            p1: 0.00019359,
            p2: 1.76187114e-05,
            k3: 0.0,
        },
    )
}

/// An Intel RealSense T265 fisheye lens (848x800, Kannala–Brandt), as its factory
/// calibration reports it.
pub fn realsense_t265_fisheye() -> Camera {
    camera(
        848,
        800,
        [284.547, 285.531, 420.948, 393.486],
        Distortion::KannalaBrandt {
            k1: -0.0015544580528512597,
            k2: 0.03598850965499878,
            k3: -0.03366529941558838,
            k4: 0.008530246179550886,
        },
    )
}

/// The camera of the VAMR course's exercise 1 (752x480, the course's radial model).
pub fn vamr_exercise1() -> Camera {
    camera(
        752,
        480,
        [420.506712, 420.610940, 355.208298, 250.336787],
        Distortion::VamrRadial {
            k1: -1.6774e-06,
            k2: 2.5847e-12,
        },
    )
}
