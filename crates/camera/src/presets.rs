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

/// The rectified left camera of the Malaga urban dataset extract (800x600, pinhole), as the
/// VAMR course distributes it.
pub const MALAGA_EXTRACT_INTRINSICS: Intrinsics = Intrinsics {
    fx: 621.18428,
    fy: 621.18428,
    cx: 404.0076,
    cy: 309.05989,
};

/// The Malaga extract's rectified left camera ([`MALAGA_EXTRACT_INTRINSICS`], 800x600).
pub fn malaga_extract_left() -> Camera {
    let k = MALAGA_EXTRACT_INTRINSICS;
    camera(800, 600, [k.fx, k.fy, k.cx, k.cy], Distortion::None)
}

/// The TUM RGB-D benchmark's published calibration of a Freiburg colour camera (640x480,
/// plumb bob): `sensor` 1, 2 or 3; `None` for another number.
pub fn tum_freiburg(sensor: u8) -> Option<Camera> {
    let (k, d): ([f64; 4], [f64; 5]) = match sensor {
        1 => (
            [517.3, 516.5, 318.6, 255.3],
            [0.2624, -0.9531, -0.0054, 0.0026, 1.1633],
        ),
        2 => (
            [520.9, 521.0, 325.1, 249.7],
            [0.2312, -0.7849, -0.0033, -0.0001, 0.9172],
        ),
        3 => ([535.4, 539.2, 320.1, 247.6], [0.0; 5]),
        _ => return None,
    };
    let distortion = if d.iter().all(|v| *v == 0.0) {
        Distortion::None
    } else {
        Distortion::RadialTangential {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d[4],
        }
    };
    Some(camera(640, 480, k, distortion))
}
