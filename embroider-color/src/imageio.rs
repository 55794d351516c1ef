//! Decoding PNG and JPEG input images into an [`RgbImage`].

use crate::error::Error;
use image::{DynamicImage, ImageFormat, RgbImage};
use std::path::Path;

/// Decodes PNG or JPEG bytes (format detected from the content) into 8-bit RGB.
///
/// 16-bit and grey images are converted; an alpha channel is composited over white, the
/// colour a transparent pixel shows on a light cloth preview, instead of exposing whatever
/// colour the transparent pixels happen to store.
pub fn decode_image(bytes: &[u8]) -> Result<RgbImage, Error> {
    decode_named(bytes, "from memory")
}

/// [`decode_image`] with errors naming `what` (a file name, or `imageData`) instead of
/// `from memory`.
pub fn decode_image_named(bytes: &[u8], what: &str) -> Result<RgbImage, Error> {
    decode_named(bytes, what)
}

/// Reads and decodes a PNG or JPEG file; errors name the file.
pub fn read_image(path: impl AsRef<Path>) -> Result<RgbImage, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| Error::ImageIo {
        path: path.to_path_buf(),
        source,
    })?;
    decode_named(&bytes, &path.display().to_string())
}

fn decode_named(bytes: &[u8], what: &str) -> Result<RgbImage, Error> {
    let err = |reason: String| Error::ImageDecode {
        what: what.to_string(),
        reason,
    };
    let format = image::guess_format(bytes)
        .map_err(|_| err("not a PNG or JPEG file (unrecognised signature)".to_string()))?;
    if !matches!(format, ImageFormat::Png | ImageFormat::Jpeg) {
        return Err(err(format!(
            "{format:?} images are not supported; use PNG or JPEG"
        )));
    }
    // The decoders return what they decoded of a file cut short (a JPEG's missing rows come
    // back grey) without an error: check the end marker first.
    if let Some(reason) = truncation(bytes, format) {
        return Err(err(reason));
    }
    let img = image::load_from_memory_with_format(bytes, format).map_err(|source| {
        Error::ImageDecoder {
            what: what.to_string(),
            source,
        }
    })?;
    let rgb = flatten(img);
    if rgb.width() == 0 || rgb.height() == 0 {
        return Err(Error::EmptyImage {
            width: rgb.width(),
            height: rgb.height(),
        });
    }
    Ok(rgb)
}

/// Why `bytes` look cut short, if they do: a JPEG must end with its end-of-image marker
/// `FF D9` (zero bytes after it, which some writers pad with, are allowed), a PNG must hold
/// its `IEND` chunk.
fn truncation(bytes: &[u8], format: ImageFormat) -> Option<String> {
    match format {
        ImageFormat::Jpeg => {
            let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
            (!bytes[..end].ends_with(&[0xFF, 0xD9])).then(|| {
                format!(
                    "truncated JPEG file: {} bytes with no end-of-image marker (FF D9)",
                    bytes.len()
                )
            })
        }
        ImageFormat::Png => (!bytes.windows(4).any(|w| w == b"IEND")).then(|| {
            format!(
                "truncated PNG file: {} bytes with no IEND chunk",
                bytes.len()
            )
        }),
        _ => None,
    }
}

fn flatten(img: DynamicImage) -> RgbImage {
    if !img.color().has_alpha() {
        return img.to_rgb8();
    }
    let rgba = img.to_rgba8();
    let mut out = RgbImage::new(rgba.width(), rgba.height());
    for (o, p) in out.pixels_mut().zip(rgba.pixels()) {
        let a = u32::from(p.0[3]);
        for k in 0..3 {
            // Integer "over white" with rounding: c * a / 255 + 255 * (1 - a / 255).
            let c = u32::from(p.0[k]) * a + 255 * (255 - a);
            o.0[k] = ((c + 127) / 255) as u8;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageEncoder, Rgba, RgbaImage};

    #[test]
    fn png_round_trip_with_alpha_over_white() {
        let mut img = RgbaImage::new(2, 1);
        img.put_pixel(0, 0, Rgba([10, 20, 30, 255]));
        img.put_pixel(1, 0, Rgba([0, 0, 0, 0]));
        let mut bytes = Vec::new();
        image::codecs::png::PngEncoder::new(&mut bytes)
            .write_image(img.as_raw(), 2, 1, image::ExtendedColorType::Rgba8)
            .unwrap();
        let rgb = decode_image(&bytes).unwrap();
        assert_eq!(rgb.get_pixel(0, 0).0, [10, 20, 30]);
        assert_eq!(rgb.get_pixel(1, 0).0, [255, 255, 255]);
    }

    #[test]
    fn jpeg_decodes_and_files_are_read() {
        let img = RgbImage::from_pixel(16, 8, image::Rgb([200, 100, 50]));
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
            .encode_image(&img)
            .unwrap();
        let back = decode_image(&bytes).unwrap();
        assert_eq!((back.width(), back.height()), (16, 8));
        let p = back.get_pixel(8, 4).0;
        assert!(
            p.iter()
                .zip([200u8, 100, 50])
                .all(|(a, b)| a.abs_diff(b) <= 3),
            "{p:?}"
        );
        let path = std::env::temp_dir().join(format!("embroider-color-{}.jpg", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_image(&path).unwrap(), back);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn garbage_and_missing_files_give_clear_errors() {
        let e = decode_image(b"hello").unwrap_err().to_string();
        assert!(e.contains("not a PNG or JPEG"), "{e}");
        let e = read_image("/nonexistent/dir/x.png")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/dir/x.png"), "{e}");
        let mut png = Vec::new();
        let img = RgbaImage::new(1, 1);
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(img.as_raw(), 1, 1, image::ExtendedColorType::Rgba8)
            .unwrap();
        png.truncate(png.len() / 2);
        assert!(matches!(decode_image(&png), Err(Error::ImageDecode { .. })));
    }

    fn noisy_jpeg() -> Vec<u8> {
        let mut state = 1u32;
        let img = RgbImage::from_fn(64, 48, |_, _| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            let v = (state >> 16).to_le_bytes();
            image::Rgb([v[0], v[1], v[0] ^ v[1]])
        });
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
            .encode_image(&img)
            .unwrap();
        bytes
    }

    #[test]
    fn truncated_jpeg_is_an_error() {
        let full = noisy_jpeg();
        assert!(decode_image(&full).is_ok());
        // Zero padding after the end marker is allowed.
        let mut padded = full.clone();
        padded.extend([0u8; 16]);
        assert!(decode_image(&padded).is_ok());
        for cut in [full.len() / 2, full.len() - 2, full.len() - 1] {
            let e = decode_image(&full[..cut]).unwrap_err().to_string();
            assert_eq!(
                e,
                format!(
                    "cannot decode image from memory: truncated JPEG file: {cut} bytes with no end-of-image marker (FF D9)"
                )
            );
        }
    }

    #[test]
    fn png_without_iend_is_an_error() {
        let img = RgbaImage::new(4, 4);
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(img.as_raw(), 4, 4, image::ExtendedColorType::Rgba8)
            .unwrap();
        assert!(decode_image(&png).is_ok());
        // Cut just before IEND: the pixels are all there, the file is not.
        let cut = png.len() - 12;
        let e = decode_image(&png[..cut]).unwrap_err().to_string();
        assert!(e.contains("truncated PNG file"), "{e}");
    }
}
