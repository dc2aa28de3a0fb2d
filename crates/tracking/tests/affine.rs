//! Affine re-alignment against a template: exact recovery of known warps (with a gain and an
//! offset on the intensities), and clear refusals.

use image::{GrayImage, Luma};
use monocle_tracking::affine::{
    align_affine, patch_len, sample_patch, AffineParams, AffineScratch, IDENTITY,
};
use monocle_tracking::Pyramid;
use proptest::prelude::*;

/// A smooth texture of several sinusoids (wavelengths 7–31 px), full of corners at every scale.
fn texture(x: f64, y: f64) -> f64 {
    let waves = [
        (0.21, 0.05, 0.3, 30.0),
        (-0.07, 0.19, 1.1, 25.0),
        (0.11, -0.13, 2.0, 20.0),
        (0.45, 0.31, 0.7, 12.0),
        (-0.29, 0.52, 2.6, 10.0),
        (0.05, 0.03, 0.1, 15.0),
    ];
    128.0
        + waves
            .iter()
            .map(|(a, b, p, amp)| amp * (a * x + b * y + p).sin())
            .sum::<f64>()
}

/// The texture seen through `x ↦ centre + m (x − origin)`, with a gain and an offset.
fn warped(m: [f64; 4], origin: [f64; 2], centre: [f64; 2], gain: f64, offset: f64) -> GrayImage {
    let det = m[0] * m[3] - m[1] * m[2];
    let inv = [m[3] / det, -m[1] / det, -m[2] / det, m[0] / det];
    GrayImage::from_fn(160, 120, |x, y| {
        let (dx, dy) = (x as f64 - centre[0], y as f64 - centre[1]);
        let (sx, sy) = (
            origin[0] + inv[0] * dx + inv[1] * dy,
            origin[1] + inv[2] * dx + inv[3] * dy,
        );
        Luma([(gain * texture(sx, sy) + offset).round().clamp(0.0, 255.0) as u8])
    })
}

fn template(at: [f32; 2]) -> Vec<f32> {
    let image = warped(IDENTITY.map(f64::from), [0.0; 2], [0.0; 2], 1.0, 0.0);
    let pyramid = Pyramid::new(&image, 1);
    let mut patch = vec![0.0; patch_len(21)];
    assert!(sample_patch(&pyramid.levels()[0], at, 21, &mut patch));
    patch
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A template turned, scaled, sheared and moved, with its intensities rescaled, is found
    /// again from a start up to a pixel off and the identity warp.
    #[test]
    fn a_known_affine_warp_is_recovered(
        angle in -0.25f64..0.25,
        scale in 0.85f64..1.2,
        shear in -0.1f64..0.1,
        dx in -0.8f32..0.8,
        dy in -0.8f32..0.8,
        gain in 0.7f64..1.3,
        offset in -20.0f64..20.0,
    ) {
        let (c, s) = (angle.cos() * scale, angle.sin() * scale);
        let m = [c, -s + shear, s, c];
        let origin = [60.3, 55.7];
        let centre = [83.6, 61.2];
        let target = Pyramid::new(&warped(m, origin, centre, gain, offset), 1);
        let patch = template([origin[0] as f32, origin[1] as f32]);
        let start = [centre[0] as f32 + dx, centre[1] as f32 + dy];
        let params = AffineParams { max_iterations: 30, ..AffineParams::default() };
        let a = align_affine(
            &target.levels()[0],
            &patch,
            start,
            IDENTITY,
            &params,
            &mut AffineScratch::default(),
        )
        .expect("textured and inside the image");
        prop_assert!(a.converged, "{a:?}");
        let error = (a.centre[0] as f64 - centre[0]).hypot(a.centre[1] as f64 - centre[1]);
        prop_assert!(error < 0.03, "centre off by {error} px: {a:?}");
        for (got, want) in a.warp.iter().zip(m) {
            prop_assert!((*got as f64 - want).abs() < 3e-3, "warp {:?} vs {m:?}", a.warp);
        }
        prop_assert!(a.correlation > 0.99, "{a:?}");
    }
}

#[test]
fn a_flat_patch_a_window_leaving_the_image_and_a_wrong_patch_are_refused() {
    let target = Pyramid::new(
        &warped(IDENTITY.map(f64::from), [0.0; 2], [0.0; 2], 1.0, 0.0),
        1,
    );
    let level = &target.levels()[0];
    let params = AffineParams::default();
    let mut scratch = AffineScratch::default();
    let flat = vec![90.0; patch_len(21)];
    assert!(align_affine(level, &flat, [80.0, 60.0], IDENTITY, &params, &mut scratch).is_none());
    let patch = template([80.0, 60.0]);
    // Near the border the warped window leaves the image.
    assert!(align_affine(level, &patch, [4.0, 60.0], IDENTITY, &params, &mut scratch).is_none());
    // Grown fivefold, it does too.
    let big = [5.0, 0.0, 0.0, 5.0];
    assert!(align_affine(level, &patch, [80.0, 60.0], big, &params, &mut scratch).is_none());
    // A patch of another window's size.
    assert!(align_affine(
        level,
        &patch[1..],
        [80.0, 60.0],
        IDENTITY,
        &params,
        &mut scratch
    )
    .is_none());
    // Its own place: found where it is, with the identity warp.
    let a = align_affine(level, &patch, [80.0, 60.0], IDENTITY, &params, &mut scratch).unwrap();
    assert!(a.converged && (a.centre[0] - 80.0).abs() < 1e-3 && (a.centre[1] - 60.0).abs() < 1e-3);
    assert!(a.correlation > 0.999);
    // A template cannot be taken across the border.
    let mut out = vec![0.0; patch_len(21)];
    assert!(!sample_patch(level, [5.0, 60.0], 21, &mut out));
    assert!(!sample_patch(level, [80.0, 60.0], 21, &mut out[1..]));
}
