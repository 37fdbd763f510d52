//! Colour images registered to depth: 8-bit RGB from PNG or JPEG files, found beside a depth
//! frame, resampled onto the depth image's pixel grid when they were stored at another
//! resolution.
//!
//! | file | accepted | refused |
//! |---|---|---|
//! | PNG | RGB, RGBA (alpha dropped), palette (expanded); 8 or 16 bits (16 → the high byte) | greyscale, greyscale + alpha |
//! | JPEG (baseline, progressive) | YCbCr / RGB / CMYK, converted to RGB | greyscale (one component) |
//!
//! **Where.** A depth frame's colour image is the first existing file of
//! [`color_candidates`]: the depth file's stem with its last `depth` replaced by `color` (then
//! `colour`, `rgb`), as `.png`, `.jpg` or `.jpeg` — `NAME_depth.png` → `NAME_color.jpg`,
//! `NAME.depth.png` → `NAME.color.png` (ARC 2017), `X-opaque-depth-img-mm.png` →
//! `X-opaque-color-img-mm.jpg`.
//!
//! **Registration.** A colour image of the depth image's size is taken as registered to it
//! (the datasets' convention, and what a camera's aligned stream gives). One of another size
//! with the same aspect ratio (ClearGrasp's 640×360 colour beside 1280×720 depth, a D415's
//! 1920×1080 colour beside 1280×720 depth after alignment) is taken as the same view at another
//! resolution and resampled bilinearly: depth pixel (u, v) reads colour at
//! ((u + ½)·W_c/W_d − ½, (v + ½)·H_c/H_d − ½), pixel centres on pixel centres ([`register_to`]).
//! Another aspect ratio cannot be the same view and is refused with [`FormatError::ColorAspect`];
//! a colour stream with its own intrinsics and extrinsics must be aligned with them instead
//! (`exograsp-recording`'s alignment, librealsense's `rs2::align`).
//!
//! Every decoder takes bytes and never panics.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use exograsp_core::ColorImage;

use crate::atomic::{write_atomic, Overwrite};
use crate::error::{FormatError, IoError};
use crate::pngio::DECODE_LIMIT_BYTES;

/// Largest width or height of a colour image, pixels (more than any camera's colour stream; a
/// forged header claiming more is refused before anything is allocated).
pub const MAX_COLOR_SIDE_PX: u32 = 16384;

/// The extensions tried for a depth frame's colour image, in order.
pub const COLOR_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The words that replace `depth` in a depth file's stem, in order.
pub const COLOR_WORDS: [&str; 3] = ["color", "colour", "rgb"];

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
const JPEG_SOI: &[u8] = &[0xFF, 0xD8, 0xFF];

fn check_size(width: u64, height: u64) -> Result<(), FormatError> {
    if width == 0 || height == 0 {
        return Err(FormatError::ZeroSize { width, height });
    }
    let side = u64::from(MAX_COLOR_SIDE_PX);
    if width > side || height > side || width * height * 4 > DECODE_LIMIT_BYTES as u64 {
        return Err(FormatError::TooLarge {
            width,
            height,
            limit_bytes: DECODE_LIMIT_BYTES,
        });
    }
    Ok(())
}

/// Decodes a colour image from PNG or JPEG bytes (told apart by their first bytes). Never
/// panics; a greyscale image is refused (a colour image is expected), as are truncated and
/// corrupt data.
pub fn decode_color(bytes: &[u8]) -> Result<ColorImage, FormatError> {
    if bytes.starts_with(PNG_SIGNATURE) {
        decode_png_color(bytes)
    } else if bytes.starts_with(JPEG_SOI) {
        decode_jpeg_color(bytes)
    } else {
        Err(FormatError::ColorFormat {
            got: format!(
                "bytes starting {:02x?} (neither PNG nor JPEG)",
                &bytes[..bytes.len().min(4)]
            ),
        })
    }
}

/// Decodes an RGB, RGBA or palette PNG (8 or 16 bits per channel) into 8-bit RGB.
pub fn decode_png_color(bytes: &[u8]) -> Result<ColorImage, FormatError> {
    let mut decoder = png::Decoder::new_with_limits(
        Cursor::new(bytes),
        png::Limits {
            bytes: DECODE_LIMIT_BYTES,
        },
    );
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let map_err = |e: png::DecodingError| FormatError::Png(e.to_string());
    let mut reader = decoder.read_info().map_err(map_err)?;
    let (width, height, color, bits) = {
        let info = reader.info();
        (
            info.width,
            info.height,
            info.color_type,
            info.bit_depth as u8,
        )
    };
    check_size(width.into(), height.into())?;
    let channels = match color {
        png::ColorType::Rgb | png::ColorType::Indexed => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Grayscale | png::ColorType::GrayscaleAlpha => {
            return Err(FormatError::ColorFormat {
                got: format!(
                    "a {bits}-bit {} PNG",
                    if color == png::ColorType::Grayscale {
                        "greyscale"
                    } else {
                        "greyscale+alpha"
                    }
                ),
            })
        }
    };
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let out = reader.next_frame(&mut buf).map_err(map_err)?;
    reader.finish().map_err(map_err)?;
    // A palette image expands to RGB, or to RGBA when it has a transparency chunk.
    let channels = match out.color_type {
        png::ColorType::Rgba => 4,
        png::ColorType::Rgb => 3,
        _ => channels,
    };
    let row = width as usize * channels;
    let mut data = Vec::with_capacity(width as usize * height as usize * 3);
    for line in buf[..out.buffer_size()].chunks_exact(out.line_size) {
        if channels == 3 {
            data.extend_from_slice(&line[..row]);
        } else {
            for px in line[..row].chunks_exact(4) {
                data.extend_from_slice(&px[..3]);
            }
        }
    }
    ColorImage::new(width, height, data).map_err(|_| FormatError::DataLength {
        width,
        height,
        len: 0,
        expected: width as usize * height as usize * 3,
    })
}

/// Decodes a colour JPEG (baseline or progressive; YCbCr, RGB or CMYK) into 8-bit RGB, strictly:
/// a truncated or corrupt stream is an error, not a partly grey image.
pub fn decode_jpeg_color(bytes: &[u8]) -> Result<ColorImage, FormatError> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let jpeg_err = |e: zune_jpeg::errors::DecodeErrors| FormatError::Jpeg(format!("{e:?}"));
    let options = DecoderOptions::new_safe()
        .set_strict_mode(true)
        .set_max_width(MAX_COLOR_SIDE_PX as usize)
        .set_max_height(MAX_COLOR_SIDE_PX as usize)
        .jpeg_set_out_colorspace(ColorSpace::RGB);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(jpeg_err)?;
    let info = decoder
        .info()
        .ok_or_else(|| FormatError::Jpeg("no image header".into()))?;
    let (width, height) = (u32::from(info.width), u32::from(info.height));
    check_size(width.into(), height.into())?;
    if matches!(
        decoder.input_colorspace(),
        Some(ColorSpace::Luma | ColorSpace::LumaA)
    ) {
        return Err(FormatError::ColorFormat {
            got: "a greyscale (one-component) JPEG".into(),
        });
    }
    let data = decoder.decode().map_err(jpeg_err)?;
    ColorImage::new(width, height, data).map_err(|e| FormatError::Jpeg(e.to_string()))
}

/// Reads a colour image file (PNG or JPEG, by content). Errors name the file.
pub fn read_color(path: impl AsRef<Path>) -> Result<ColorImage, IoError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| IoError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    decode_color(&bytes).map_err(|e| IoError::format(path, e))
}

/// Where a depth frame's colour image may be, in the order tried (see the module
/// documentation); empty when the file's stem has no `depth` in it.
pub fn color_candidates(depth: &Path) -> Vec<PathBuf> {
    let Some(stem) = depth.file_stem().and_then(|s| s.to_str()) else {
        return Vec::new();
    };
    let Some(at) = stem.rfind("depth") else {
        return Vec::new();
    };
    let (head, tail) = (&stem[..at], &stem[at + "depth".len()..]);
    COLOR_WORDS
        .iter()
        .flat_map(|word| {
            COLOR_EXTENSIONS
                .iter()
                .map(move |ext| depth.with_file_name(format!("{head}{word}{tail}.{ext}")))
        })
        .collect()
}

/// The colour image beside a depth frame, if there is one ([`color_candidates`]).
pub fn find_color_for(depth: &Path) -> Option<PathBuf> {
    color_candidates(depth).into_iter().find(|c| c.is_file())
}

/// The colour image on a depth image's pixel grid (`width` × `height`): as it is when it has
/// that size; resampled bilinearly when it has the same aspect ratio at another resolution
/// (see the module documentation); [`FormatError::ColorAspect`] otherwise. The aspect ratios
/// count as equal when the colour image scaled to the depth image's height is within half a pixel
/// of its width.
pub fn register_to(color: ColorImage, width: u32, height: u32) -> Result<ColorImage, FormatError> {
    if (color.width, color.height) == (width, height) {
        return Ok(color);
    }
    let (cw, ch) = (f64::from(color.width), f64::from(color.height));
    let (dw, dh) = (f64::from(width), f64::from(height));
    if width == 0 || height == 0 || (cw * dh / ch - dw).abs() > 0.5 {
        return Err(FormatError::ColorAspect {
            color: (color.width, color.height),
            depth: (width, height),
        });
    }
    let (sx, sy) = (cw / dw, ch / dh);
    // Per column: the left source column and its weight (the same for every row).
    let cols: Vec<(usize, usize, f32)> = (0..width)
        .map(|u| {
            let x = ((f64::from(u) + 0.5) * sx - 0.5).clamp(0.0, cw - 1.0);
            let x0 = x.floor() as usize;
            let x1 = (x0 + 1).min(color.width as usize - 1);
            (x0, x1, (x - x0 as f64) as f32)
        })
        .collect();
    let stride = color.width as usize * 3;
    let mut data = Vec::with_capacity(width as usize * height as usize * 3);
    for v in 0..height {
        let y = ((f64::from(v) + 0.5) * sy - 0.5).clamp(0.0, ch - 1.0);
        let y0 = y.floor() as usize;
        let y1 = (y0 + 1).min(color.height as usize - 1);
        let wy = (y - y0 as f64) as f32;
        let (r0, r1) = (&color.data[y0 * stride..], &color.data[y1 * stride..]);
        for &(x0, x1, wx) in &cols {
            for c in 0..3 {
                let top = f32::from(r0[3 * x0 + c]) * (1.0 - wx) + f32::from(r0[3 * x1 + c]) * wx;
                let bottom =
                    f32::from(r1[3 * x0 + c]) * (1.0 - wx) + f32::from(r1[3 * x1 + c]) * wx;
                data.push((top * (1.0 - wy) + bottom * wy).round() as u8);
            }
        }
    }
    Ok(ColorImage {
        width,
        height,
        data,
    })
}

/// Reads the colour image at `path` onto a `width` × `height` depth image's pixel grid
/// ([`read_color`], then [`register_to`]); errors name the file.
pub fn read_color_registered(
    path: impl AsRef<Path>,
    width: u32,
    height: u32,
) -> Result<ColorImage, IoError> {
    let path = path.as_ref();
    let color = read_color(path)?;
    register_to(color, width, height).map_err(|e| IoError::format(path, e))
}

/// Encodes a colour image as an 8-bit RGB PNG.
pub fn encode_color_png(color: &ColorImage) -> Result<Vec<u8>, FormatError> {
    if color.width == 0 || color.height == 0 {
        return Err(FormatError::ZeroSize {
            width: color.width.into(),
            height: color.height.into(),
        });
    }
    let expected = color.width as usize * color.height as usize * 3;
    if color.data.len() != expected {
        return Err(FormatError::DataLength {
            width: color.width,
            height: color.height,
            len: color.data.len(),
            expected,
        });
    }
    let enc_err = |e: png::EncodingError| FormatError::Encode(e.to_string());
    let mut out = Vec::with_capacity(expected / 2);
    {
        let mut encoder = png::Encoder::new(&mut out, color.width, color.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header().map_err(enc_err)?;
        writer.write_image_data(&color.data).map_err(enc_err)?;
        writer.finish().map_err(enc_err)?;
    }
    Ok(out)
}

/// Writes a colour image as an 8-bit RGB PNG, atomically; refuses to replace an existing file
/// unless `overwrite` allows it.
pub fn write_color_png(
    path: impl AsRef<Path>,
    color: &ColorImage,
    overwrite: Overwrite,
) -> Result<(), IoError> {
    let path = path.as_ref();
    let bytes = encode_color_png(color).map_err(|e| IoError::format(path, e))?;
    write_atomic(path, &bytes, overwrite)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32) -> ColorImage {
        let data = (0..w * h)
            .flat_map(|i| [(i % 256) as u8, (i / 7 % 256) as u8, 200])
            .collect();
        ColorImage::new(w, h, data).unwrap()
    }

    fn png_of(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut e = png::Encoder::new(&mut out, w, h);
            e.set_color(color);
            e.set_depth(depth);
            if color == png::ColorType::Indexed {
                e.set_palette(vec![10, 20, 30, 40, 50, 60]);
            }
            let mut w = e.write_header().unwrap();
            w.write_image_data(data).unwrap();
        }
        out
    }

    #[test]
    fn png_rgb_round_trips_and_rgba_palette_16_bit_decode_to_rgb() {
        let c = image(5, 3);
        let bytes = encode_color_png(&c).unwrap();
        assert_eq!(decode_color(&bytes).unwrap(), c);
        let rgba = png_of(
            2,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            &[1, 2, 3, 99, 4, 5, 6, 0],
        );
        assert_eq!(decode_color(&rgba).unwrap().data, vec![1, 2, 3, 4, 5, 6]);
        let pal = png_of(2, 1, png::ColorType::Indexed, png::BitDepth::Eight, &[1, 0]);
        assert_eq!(
            decode_color(&pal).unwrap().data,
            vec![40, 50, 60, 10, 20, 30]
        );
        let rgb16 = png_of(
            1,
            1,
            png::ColorType::Rgb,
            png::BitDepth::Sixteen,
            &[0xAB, 0xCD, 0x12, 0x34, 0xFF, 0x00],
        );
        assert_eq!(decode_color(&rgb16).unwrap().data, vec![0xAB, 0x12, 0xFF]);
    }

    #[test]
    fn grey_truncated_and_foreign_bytes_are_refused() {
        let grey = png_of(
            2,
            2,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[0; 4],
        );
        let e = decode_color(&grey).unwrap_err().to_string();
        assert!(
            e.contains("expected a colour (RGB) image") && e.contains("greyscale"),
            "{e}"
        );
        let c = encode_color_png(&image(8, 8)).unwrap();
        assert!(decode_color(&c[..c.len() - 20]).is_err());
        let e = decode_color(b"GIF89a....").unwrap_err().to_string();
        assert!(e.contains("neither PNG nor JPEG"), "{e}");
        assert!(decode_color(&[]).is_err());
    }

    #[test]
    fn the_fixture_jpegs_decode_strictly() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/uois_lab_tabletop");
        let c = read_color(dir.join("image_0000_color.jpg")).unwrap();
        assert_eq!((c.width, c.height, c.data.len()), (640, 480, 640 * 480 * 3));
        // Not a grey image: the channels differ somewhere.
        assert!(c.data.chunks_exact(3).any(|p| p[0] != p[1] || p[1] != p[2]));
        let bytes = std::fs::read(dir.join("image_0000_color.jpg")).unwrap();
        let e = decode_color(&bytes[..bytes.len() / 2]).unwrap_err();
        assert!(matches!(e, FormatError::Jpeg(_)), "{e}");
    }

    #[test]
    fn candidates_replace_the_last_depth_in_the_stem() {
        let c = color_candidates(Path::new("d/NAME_depth.png"));
        assert_eq!(c[0], Path::new("d/NAME_color.png"));
        assert_eq!(c[1], Path::new("d/NAME_color.jpg"));
        assert_eq!(c.len(), 9);
        assert!(c.contains(&PathBuf::from("d/NAME_rgb.jpeg")));
        let c = color_candidates(Path::new("a.depth.png"));
        assert_eq!(c[1], Path::new("a.color.jpg"));
        let c = color_candidates(Path::new("x-depth-opaque-depth-img-mm.png"));
        assert_eq!(c[0], Path::new("x-depth-opaque-color-img-mm.png"));
        assert!(color_candidates(Path::new("frame.png")).is_empty());
    }

    #[test]
    fn registration_keeps_the_same_size_and_resamples_the_same_aspect() {
        let c = image(4, 2);
        assert_eq!(register_to(c.clone(), 4, 2).unwrap(), c);
        // Twice the size: each colour pixel covers 2 × 2 depth pixels; the centre of depth pixel
        // (1, 0) is at colour x = 0.25, a quarter of the way to colour pixel 1.
        let up = register_to(c.clone(), 8, 4).unwrap();
        assert_eq!((up.width, up.height), (8, 4));
        assert_eq!(up.at(0, 0), c.at(0, 0));
        assert_eq!(up.at(7, 3), c.at(3, 1));
        let expect = (0.75 * f64::from(c.at(0, 0)[0]) + 0.25 * f64::from(c.at(1, 0)[0])).round();
        assert_eq!(f64::from(up.at(1, 0)[0]), expect);
        // Half the size: depth pixel (0, 0) is the mean of colour pixels (0..2, 0..2).
        let big = image(8, 4);
        let down = register_to(big.clone(), 4, 2).unwrap();
        let mean = (0..2)
            .flat_map(|y| (0..2).map(move |x| (x, y)))
            .map(|(x, y)| f64::from(big.at(x, y)[1]))
            .sum::<f64>()
            / 4.0;
        assert!((f64::from(down.at(0, 0)[1]) - mean).abs() <= 0.5);
        let e = register_to(c, 4, 3).unwrap_err().to_string();
        assert!(
            e.contains("4x2") && e.contains("4x3") && e.contains("aspect"),
            "{e}"
        );
    }

    #[test]
    fn writing_refuses_to_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a_color.png");
        write_color_png(&p, &image(3, 3), Overwrite::Refuse).unwrap();
        assert_eq!(read_color(&p).unwrap(), image(3, 3));
        assert!(matches!(
            write_color_png(&p, &image(3, 3), Overwrite::Refuse),
            Err(IoError::Exists { .. })
        ));
    }
}
