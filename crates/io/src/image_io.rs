//! Image decoding to 8-bit grayscale.

use std::path::Path;

use image::{DynamicImage, GrayImage};

use crate::IoError;

/// BT.601 luma of an 8-bit RGB triple, rounded: `Y = 0.299 R + 0.587 G + 0.114 B`.
pub fn luma_bt601(r: u8, g: u8, b: u8) -> u8 {
    // Fixed point with 16 fractional bits; 0.299 + 0.587 + 0.114 = 1 keeps white at 255.
    let y = 19595 * r as u32 + 38470 * g as u32 + 7471 * b as u32;
    ((y + 32768) >> 16) as u8
}

/// Converts any decoded image to 8-bit grayscale: grayscale passes through, colour goes
/// through BT.601 luma, 16-bit samples are scaled to 8 bits with rounding.
pub fn to_gray8(img: DynamicImage) -> GrayImage {
    match img {
        DynamicImage::ImageLuma8(g) => g,
        DynamicImage::ImageLuma16(g) => {
            let (w, h) = g.dimensions();
            let data = g.into_raw().into_iter().map(scale16).collect();
            GrayImage::from_raw(w, h, data).unwrap_or_else(|| GrayImage::new(w, h))
        }
        DynamicImage::ImageLumaA8(_) | DynamicImage::ImageLumaA16(_) => {
            to_gray8(DynamicImage::ImageLuma16(img.to_luma16()))
        }
        other if has_16_bits(&other) => {
            let rgb = other.to_rgb16();
            let (w, h) = rgb.dimensions();
            let data = rgb
                .pixels()
                .map(|p| luma_bt601(scale16(p[0]), scale16(p[1]), scale16(p[2])))
                .collect();
            GrayImage::from_raw(w, h, data).unwrap_or_else(|| GrayImage::new(w, h))
        }
        other => {
            let rgb = other.to_rgb8();
            let (w, h) = rgb.dimensions();
            let data = rgb.pixels().map(|p| luma_bt601(p[0], p[1], p[2])).collect();
            GrayImage::from_raw(w, h, data).unwrap_or_else(|| GrayImage::new(w, h))
        }
    }
}

fn has_16_bits(img: &DynamicImage) -> bool {
    matches!(
        img,
        DynamicImage::ImageRgb16(_)
            | DynamicImage::ImageRgba16(_)
            | DynamicImage::ImageRgb32F(_)
            | DynamicImage::ImageRgba32F(_)
    )
}

fn scale16(v: u16) -> u8 {
    ((v as u32 * 255 + 32767) / 65535) as u8
}

/// Decodes a PNG or JPEG (by content, not by extension) into 8-bit grayscale.
pub fn read_gray(path: &Path) -> Result<GrayImage, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    decode_gray(path, &bytes)
}

/// Decodes the bytes of an image file (any format the crate reads, by content) into 8-bit
/// grayscale; `name` names it in errors.
pub fn decode_gray(name: &Path, bytes: &[u8]) -> Result<GrayImage, IoError> {
    if let Some(why) = truncated_jpeg(bytes) {
        return Err(IoError::Image {
            path: name.to_path_buf(),
            message: why.into(),
        });
    }
    let img = image::load_from_memory(bytes).map_err(|e| IoError::Image {
        path: name.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(to_gray8(img))
}

/// Why a JPEG's bytes are cut short, if they are: JPEG decoders fill what is missing with grey
/// and say nothing, so the end-of-image marker is looked for. The entropy-coded data after
/// the first start-of-scan marker (`FF DA`) never holds `FF D9` (a data byte `FF` is stuffed
/// as `FF 00`), so a whole file has its end-of-image marker after it.
fn truncated_jpeg(bytes: &[u8]) -> Option<&'static str> {
    if !bytes.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    let find = |from: usize, marker: [u8; 2]| {
        bytes
            .get(from..)?
            .windows(2)
            .position(|w| w == marker)
            .map(|i| from + i)
    };
    let Some(scan) = find(2, [0xFF, 0xDA]) else {
        return Some("a JPEG without image data (no start-of-scan marker): the file is cut short");
    };
    find(scan + 2, [0xFF, 0xD9]).is_none().then_some(
        "a JPEG cut short (no end-of-image marker after its image data): the file is truncated",
    )
}

/// The width and height of an image file, from its header only.
pub fn read_dimensions(path: &Path) -> Result<(u32, u32), IoError> {
    image::image_dimensions(path).map_err(|e| IoError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes an 8-bit grayscale PNG, atomically ([`crate::atomic`]).
pub fn write_png(path: &Path, img: &GrayImage) -> Result<(), IoError> {
    write_encoded(path, |w| img.write_to(w, image::ImageFormat::Png))
}

/// Writes an 8-bit RGB PNG, atomically ([`crate::atomic`]).
pub fn write_rgb_png(path: &Path, img: &image::RgbImage) -> Result<(), IoError> {
    write_encoded(path, |w| img.write_to(w, image::ImageFormat::Png))
}

/// Encodes in memory with `encode`, then writes atomically.
fn write_encoded(
    path: &Path,
    encode: impl FnOnce(&mut std::io::Cursor<Vec<u8>>) -> image::ImageResult<()>,
) -> Result<(), IoError> {
    let mut buffer = std::io::Cursor::new(Vec::new());
    encode(&mut buffer).map_err(|e| IoError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    crate::atomic::write_atomic(path, buffer.get_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bt601_matches_the_float_formula() {
        for &(r, g, b) in &[
            (0u8, 0u8, 0u8),
            (255, 255, 255),
            (255, 0, 0),
            (0, 255, 0),
            (0, 0, 255),
            (12, 200, 77),
            (131, 7, 250),
        ] {
            let exact = (0.299 * r as f64 + 0.587 * g as f64 + 0.114 * b as f64).round() as u8;
            let got = luma_bt601(r, g, b);
            assert!(
                (got as i32 - exact as i32).abs() <= 1,
                "{r} {g} {b}: {got} vs {exact}"
            );
        }
        assert_eq!(luma_bt601(255, 255, 255), 255);
    }

    #[test]
    fn rgb_and_16_bit_images_convert() {
        let rgb = image::RgbImage::from_pixel(2, 2, image::Rgb([255, 0, 0]));
        let g = to_gray8(DynamicImage::ImageRgb8(rgb));
        assert_eq!(g.get_pixel(0, 0)[0], 76);
        let g16 = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(
            2,
            2,
            image::Luma([65535]),
        );
        assert_eq!(
            to_gray8(DynamicImage::ImageLuma16(g16)).get_pixel(1, 1)[0],
            255
        );
    }
}
