//! Single-channel PNG encoding and decoding shared by depth and label images.

use std::io::Cursor;

use crate::error::FormatError;

/// Largest pixel buffer the decoder allocates (256 MiB: a 16-bit 8192×8192 image and then some).
pub const DECODE_LIMIT_BYTES: usize = 256 * 1024 * 1024;

/// A decoded single-channel PNG.
pub(crate) struct GrayPng {
    pub width: u32,
    pub height: u32,
    /// 8 or 16.
    pub bit_depth: u8,
    /// Row-major values (8-bit values widened).
    pub data: Vec<u16>,
    /// `tEXt` chunks before the image data: (keyword, text).
    pub texts: Vec<(String, String)>,
}

fn color_name(c: png::ColorType) -> &'static str {
    match c {
        png::ColorType::Grayscale => "greyscale",
        png::ColorType::GrayscaleAlpha => "greyscale+alpha",
        png::ColorType::Rgb => "RGB",
        png::ColorType::Rgba => "RGBA",
        png::ColorType::Indexed => "palette",
    }
}

/// Width and height from the IHDR chunk, if the bytes start like a PNG.
fn ihdr_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if bytes.len() < 24 || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    Some((w, h))
}

/// Decodes a greyscale PNG of one of `accepted_bits` (8 and/or 16); `expected` describes what is
/// accepted for the error message. Never panics on any input.
pub(crate) fn decode_gray(
    bytes: &[u8],
    accepted_bits: &[u8],
    expected: &'static str,
) -> Result<GrayPng, FormatError> {
    if let Some((w, h)) = ihdr_size(bytes) {
        if w == 0 || h == 0 {
            return Err(FormatError::ZeroSize {
                width: w.into(),
                height: h.into(),
            });
        }
    }
    let map_err = |e: png::DecodingError| match e {
        png::DecodingError::LimitsExceeded => {
            let (w, h) = ihdr_size(bytes).unwrap_or((0, 0));
            FormatError::TooLarge {
                width: w.into(),
                height: h.into(),
                limit_bytes: DECODE_LIMIT_BYTES,
            }
        }
        other => FormatError::Png(other.to_string()),
    };
    let mut decoder = png::Decoder::new_with_limits(
        Cursor::new(bytes),
        png::Limits {
            bytes: DECODE_LIMIT_BYTES,
        },
    );
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(map_err)?;
    let (width, height, bits, color, texts) = {
        let info = reader.info();
        let texts = info
            .uncompressed_latin1_text
            .iter()
            .map(|t| (t.keyword.clone(), t.text.clone()))
            .collect::<Vec<_>>();
        (
            info.width,
            info.height,
            info.bit_depth as u8,
            info.color_type,
            texts,
        )
    };
    if width == 0 || height == 0 {
        return Err(FormatError::ZeroSize {
            width: width.into(),
            height: height.into(),
        });
    }
    if color != png::ColorType::Grayscale || !accepted_bits.contains(&bits) {
        return Err(FormatError::PngFormat {
            expected,
            got: format!("{bits}-bit {}", color_name(color)),
        });
    }
    // Check the size before allocating: `vec![0; n]` of a forged huge size would "succeed"
    // lazily on overcommitting systems and fail later.
    let needed = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(usize::from(bits).div_ceil(8)));
    match needed {
        Some(n) if n <= DECODE_LIMIT_BYTES => {}
        _ => {
            return Err(FormatError::TooLarge {
                width: width.into(),
                height: height.into(),
                limit_bytes: DECODE_LIMIT_BYTES,
            })
        }
    }
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let out = reader.next_frame(&mut buf).map_err(map_err)?;
    // Read to IEND so that a file cut after its image data is still reported as truncated.
    reader.finish().map_err(map_err)?;
    let n = width as usize * height as usize;
    let data: Vec<u16> = if bits == 16 {
        // png 0.17 hands out 16-bit samples as big-endian byte pairs.
        let row_bytes = width as usize * 2;
        let mut data = Vec::with_capacity(n);
        for row in buf[..out.buffer_size()].chunks_exact(out.line_size) {
            data.extend(
                row[..row_bytes]
                    .chunks_exact(2)
                    .map(|b| u16::from_be_bytes([b[0], b[1]])),
            );
        }
        data
    } else {
        let mut data = Vec::with_capacity(n);
        for row in buf[..out.buffer_size()].chunks_exact(out.line_size) {
            data.extend(row[..width as usize].iter().map(|&b| u16::from(b)));
        }
        data
    };
    if data.len() != n {
        return Err(FormatError::DataLength {
            width,
            height,
            len: data.len(),
            expected: n,
        });
    }
    Ok(GrayPng {
        width,
        height,
        bit_depth: bits,
        data,
        texts,
    })
}

/// Encodes row-major 16-bit values as a 16-bit greyscale PNG, with optional `tEXt` chunks.
pub(crate) fn encode_gray16(
    width: u32,
    height: u32,
    data: &[u16],
    texts: &[(&str, String)],
) -> Result<Vec<u8>, FormatError> {
    if width == 0 || height == 0 {
        return Err(FormatError::ZeroSize {
            width: width.into(),
            height: height.into(),
        });
    }
    let expected = width as usize * height as usize;
    if data.len() != expected {
        return Err(FormatError::DataLength {
            width,
            height,
            len: data.len(),
            expected,
        });
    }
    let enc_err = |e: png::EncodingError| FormatError::Encode(e.to_string());
    let mut out = Vec::with_capacity(expected);
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Sixteen);
        encoder.set_compression(png::Compression::Fast);
        encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        for (key, text) in texts {
            encoder
                .add_text_chunk((*key).to_owned(), text.clone())
                .map_err(enc_err)?;
        }
        let mut writer = encoder.write_header().map_err(enc_err)?;
        let mut be = Vec::with_capacity(expected * 2);
        for v in data {
            be.extend_from_slice(&v.to_be_bytes());
        }
        writer.write_image_data(&be).map_err(enc_err)?;
        writer.finish().map_err(enc_err)?;
    }
    Ok(out)
}
