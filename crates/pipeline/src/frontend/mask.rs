//! The user's mask of where the camera sees the scene, as the frontend uses it: binary, and
//! eroded so that no corner window or track reaches a masked pixel.

use image::GrayImage;
use monocle_camera::Camera;

use crate::error::PipelineError;

/// Pixels kept clear of a mask's black region: a corner's response window (and KLT's) reaches
/// this far, and the edge of a masked-out object seen by the camera is itself a strong,
/// static corner that no track should hold.
const MASK_MARGIN: u32 = 4;

/// `mask` eroded by a square of radius `r`: a pixel stays white only if every pixel within
/// `r` of it (in x and y) is white. Two passes of a running minimum.
fn erode(mask: &GrayImage, r: u32) -> GrayImage {
    let (w, h) = mask.dimensions();
    let pass = |src: &GrayImage, horizontal: bool| {
        GrayImage::from_fn(w, h, |x, y| {
            let (c, n) = if horizontal { (x, w) } else { (y, h) };
            let (lo, hi) = (c.saturating_sub(r), (c + r).min(n - 1));
            let white = (lo..=hi).all(|k| {
                let (px, py) = if horizontal { (k, y) } else { (x, k) };
                src.get_pixel(px, py)[0] != 0
            });
            image::Luma([if white { 255 } else { 0 }])
        })
    };
    pass(&pass(mask, true), false)
}

/// `mask` as 0 (never used) and 255 (used), eroded by [`MASK_MARGIN`], checked against the
/// camera.
pub(crate) fn binary_mask(camera: &Camera, mask: &GrayImage) -> Result<GrayImage, PipelineError> {
    if mask.dimensions() != (camera.width(), camera.height()) {
        return Err(PipelineError::MaskSize {
            got_w: mask.width(),
            got_h: mask.height(),
            want_w: camera.width(),
            want_h: camera.height(),
        });
    }
    let mut binary = mask.clone();
    for p in binary.iter_mut() {
        *p = if *p >= 128 { 255 } else { 0 };
    }
    let binary = erode(&binary, MASK_MARGIN);
    let used = binary.iter().filter(|p| **p == 255).count();
    let total = binary.len();
    if used * 100 < total {
        return Err(PipelineError::MaskEmpty { used, total });
    }
    Ok(binary)
}
