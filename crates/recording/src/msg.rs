//! The few ROS message types a RealSense depth stream is made of, decoded from either
//! serialisation, and the conversion of their pixels into depth values.

use crate::wire::{WireError, WireReader};

/// `std_msgs/Header` (ROS 1 has a `seq` counter; ROS 2 does not).
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// ROS 1 sequence number (librealsense stores the frame number here); `None` in ROS 2.
    pub seq: Option<u32>,
    /// Stamp, seconds.
    pub stamp_s: f64,
}

/// `sensor_msgs/Image`, pixels borrowed.
#[derive(Debug, Clone, PartialEq)]
pub struct Image<'a> {
    /// Message header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`mono16`, `16UC1`, …).
    pub encoding: String,
    /// Whether 16-bit values are big endian.
    pub is_bigendian: bool,
    /// Bytes per row.
    pub step: u32,
    /// Pixel bytes.
    pub data: &'a [u8],
}

/// `sensor_msgs/CompressedImage`, payload borrowed.
#[derive(Debug, Clone, PartialEq)]
pub struct CompressedImage<'a> {
    /// Message header.
    pub header: Header,
    /// Format string, e.g. `16UC1; compressedDepth png`.
    pub format: String,
    /// Compressed payload.
    pub data: &'a [u8],
}

/// The part of `sensor_msgs/CameraInfo` the pinhole model needs.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Distortion model name (`plumb_bob`, `Brown Conrady`, …).
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Row-major 3×3 camera matrix `[fx 0 cx; 0 fy cy; 0 0 1]`.
    pub k: [f64; 9],
}

/// Which serialisation a message uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Serialization {
    /// ROS 1 (`.bag`).
    Ros1,
    /// ROS 2 CDR (`.db3`).
    Cdr,
}

/// A reader for one message in `ser`.
pub fn reader(ser: Serialization, bytes: &[u8]) -> Result<WireReader<'_>, WireError> {
    match ser {
        Serialization::Ros1 => Ok(WireReader::ros1(bytes)),
        Serialization::Cdr => WireReader::cdr(bytes),
    }
}

fn header(r: &mut WireReader<'_>, ser: Serialization) -> Result<Header, WireError> {
    let seq = match ser {
        Serialization::Ros1 => Some(r.u32("header.seq")?),
        Serialization::Cdr => None,
    };
    let sec = match ser {
        Serialization::Ros1 => f64::from(r.u32("header.stamp.sec")?),
        Serialization::Cdr => f64::from(r.i32("header.stamp.sec")?),
    };
    let nanosec = r.u32("header.stamp.nanosec")?;
    r.string("header.frame_id")?;
    Ok(Header {
        seq,
        stamp_s: sec + f64::from(nanosec) / 1e9,
    })
}

/// Decodes a `sensor_msgs/Image`.
pub fn image(ser: Serialization, bytes: &[u8]) -> Result<Image<'_>, WireError> {
    let mut r = reader(ser, bytes)?;
    Ok(Image {
        header: header(&mut r, ser)?,
        height: r.u32("height")?,
        width: r.u32("width")?,
        encoding: r.string("encoding")?,
        is_bigendian: r.u8("is_bigendian")? != 0,
        step: r.u32("step")?,
        data: r.byte_seq("data")?,
    })
}

/// Decodes a `sensor_msgs/CompressedImage`.
pub fn compressed_image(
    ser: Serialization,
    bytes: &[u8],
) -> Result<CompressedImage<'_>, WireError> {
    let mut r = reader(ser, bytes)?;
    Ok(CompressedImage {
        header: header(&mut r, ser)?,
        format: r.string("format")?,
        data: r.byte_seq("data")?,
    })
}

/// Decodes the leading fields of a `sensor_msgs/CameraInfo` (up to `K`).
pub fn camera_info(ser: Serialization, bytes: &[u8]) -> Result<CameraInfo, WireError> {
    let mut r = reader(ser, bytes)?;
    header(&mut r, ser)?;
    Ok(CameraInfo {
        height: r.u32("height")?,
        width: r.u32("width")?,
        distortion_model: r.string("distortion_model")?,
        d: r.f64_seq("D")?,
        k: r.f64_array::<9>("K")?,
    })
}

/// Decodes a `std_msgs/String`.
pub fn string(ser: Serialization, bytes: &[u8]) -> Result<String, WireError> {
    reader(ser, bytes)?.string("data")
}

/// Decodes a `std_msgs/Float32`.
pub fn float32(ser: Serialization, bytes: &[u8]) -> Result<f32, WireError> {
    reader(ser, bytes)?.f32("data")
}

/// Decodes a ROS 1 `realsense_msgs/StreamInfo`: `(fps, encoding)`.
pub fn ros1_stream_info(bytes: &[u8]) -> Result<(u32, String), WireError> {
    let mut r = WireReader::ros1(bytes);
    Ok((r.u32("fps")?, r.string("encoding")?))
}

/// Decodes a ROS 1 `diagnostic_msgs/KeyValue`: `(key, value)`.
pub fn ros1_key_value(bytes: &[u8]) -> Result<(String, String), WireError> {
    let mut r = WireReader::ros1(bytes);
    Ok((r.string("key")?, r.string("value")?))
}

/// Looks `key` up in a librealsense `key=value;key=value` string (what its ROS 2 writer stores in
/// `std_msgs/String` topics).
pub fn kv_lookup<'s>(text: &'s str, key: &str) -> Option<&'s str> {
    text.split(';').find_map(|pair| {
        let (k, v) = pair.split_once('=')?;
        (k.trim() == key).then(|| v.trim())
    })
}

/// The decimal value a writer meant when it stored `x` as a 32-bit float (librealsense keeps
/// intrinsics and depth units as `float`): the shortest decimal that round-trips to `x`, so
/// 0.001f32 becomes 0.001, not 0.0010000000474974513.
pub fn f32_as_decimal(x: f32) -> f64 {
    x.to_string().parse::<f64>().unwrap_or(f64::from(x))
}

/// [`f32_as_decimal`] for a value that arrived as `f64` but may have been widened from `f32`;
/// values that are not exactly representable as `f32` are kept as they are.
pub fn f64_maybe_f32(x: f64) -> f64 {
    let narrowed = x as f32;
    if f64::from(narrowed) == x {
        f32_as_decimal(narrowed)
    } else {
        x
    }
}

/// Why pixels could not be turned into depth values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PixelError {
    /// Not a 16-bit single-channel depth encoding.
    #[error("unsupported image encoding `{0}` (expected a 16-bit depth encoding: `mono16`, `16UC1` or `Z16`)")]
    Encoding(String),
    /// Row stride or buffer too small for the stated size.
    #[error("{width}x{height} image with step {step} needs {needed} bytes but has {have}")]
    Size {
        /// Columns.
        width: u32,
        /// Rows.
        height: u32,
        /// Bytes per row.
        step: u32,
        /// Bytes needed.
        needed: u64,
        /// Bytes present.
        have: usize,
    },
    /// The compressed payload could not be decoded.
    #[error("{0}")]
    Compressed(String),
    /// Not an 8-bit colour encoding.
    #[error(
        "unsupported colour encoding `{0}` (expected `rgb8`, `bgr8`, `rgba8` or `bgra8`, or a \
         PNG / JPEG compressed colour image)"
    )]
    ColorEncoding(String),
}

/// Whether `encoding` names 16-bit single-channel depth.
pub fn is_depth16(encoding: &str) -> bool {
    matches!(
        encoding.to_ascii_lowercase().as_str(),
        "mono16" | "16uc1" | "z16"
    )
}

/// Checks that an `Image`'s row stride and buffer hold its rows of `bytes_per_pixel`-byte pixels.
fn check_rows(img: &Image<'_>, bytes_per_pixel: u64) -> Result<(), PixelError> {
    let row_bytes = u64::from(img.width) * bytes_per_pixel;
    let needed = if img.height == 0 {
        0
    } else {
        u64::from(img.step) * u64::from(img.height - 1) + row_bytes
    };
    if u64::from(img.step) < row_bytes || (img.data.len() as u64) < needed {
        return Err(PixelError::Size {
            width: img.width,
            height: img.height,
            step: img.step,
            needed: needed.max(row_bytes * u64::from(img.height)),
            have: img.data.len(),
        });
    }
    Ok(())
}

/// Row-major `u16` depth values of a raw 16-bit `Image`.
pub fn image_depth(img: &Image<'_>) -> Result<Vec<u16>, PixelError> {
    if !is_depth16(&img.encoding) {
        return Err(PixelError::Encoding(img.encoding.clone()));
    }
    check_rows(img, 2)?;
    let (w, step) = (img.width as usize, img.step as usize);
    let mut out = Vec::with_capacity(w * img.height as usize);
    for row in 0..img.height as usize {
        let bytes = &img.data[row * step..row * step + 2 * w];
        if img.is_bigendian {
            out.extend(
                bytes
                    .chunks_exact(2)
                    .map(|p| u16::from_be_bytes([p[0], p[1]])),
            );
        } else {
            out.extend(
                bytes
                    .chunks_exact(2)
                    .map(|p| u16::from_le_bytes([p[0], p[1]])),
            );
        }
    }
    Ok(out)
}

/// `geometry_msgs/Transform` (ROS 1): translation (m) and rotation quaternion (x, y, z, w).
pub fn ros1_transform(bytes: &[u8]) -> Result<([f64; 3], [f64; 4]), WireError> {
    let mut r = WireReader::ros1(bytes);
    let t = r.f64_array::<3>("translation")?;
    let q = r.f64_array::<4>("rotation")?;
    Ok((t, q))
}

/// Channels and their order of an 8-bit colour encoding: (bytes per pixel, BGR order).
fn color_layout(encoding: &str) -> Option<(usize, bool)> {
    match encoding.to_ascii_lowercase().as_str() {
        "rgb8" => Some((3, false)),
        "bgr8" => Some((3, true)),
        "rgba8" => Some((4, false)),
        "bgra8" => Some((4, true)),
        _ => None,
    }
}

/// Row-major RGB bytes (3 per pixel) of a raw colour `Image` (`rgb8`, `bgr8`, `rgba8`, `bgra8`;
/// the row stride honoured, alpha dropped).
pub fn image_rgb(img: &Image<'_>) -> Result<Vec<u8>, PixelError> {
    let (bpp, bgr) = color_layout(&img.encoding)
        .ok_or_else(|| PixelError::ColorEncoding(img.encoding.clone()))?;
    check_rows(img, bpp as u64)?;
    let (w, step) = (img.width as usize, img.step as usize);
    let mut out = Vec::with_capacity(3 * w * img.height as usize);
    for row in 0..img.height as usize {
        for px in img.data[row * step..row * step + bpp * w].chunks_exact(bpp) {
            if bgr {
                out.extend_from_slice(&[px[2], px[1], px[0]]);
            } else {
                out.extend_from_slice(&px[..3]);
            }
        }
    }
    Ok(out)
}

/// `(width, height, RGB bytes)` of a compressed colour `CompressedImage` (`rgb8; png compressed
/// bgr8`, what librealsense ≥ 2.57 writes to `.db3`, or JPEG): the payload is decoded as the PNG
/// or JPEG it is (a PNG / JPEG stores its own channel order, RGB once decoded).
pub fn compressed_rgb(img: &CompressedImage<'_>) -> Result<(u32, u32, Vec<u8>), PixelError> {
    let format = img.format.to_ascii_lowercase();
    if !(format.contains("png") || format.contains("jpeg") || format.contains("jpg")) {
        return Err(PixelError::ColorEncoding(img.format.clone()));
    }
    let c = exograsp_io::color::decode_color(img.data)
        .map_err(|e| PixelError::Compressed(format!("`{}` payload: {e}", img.format)))?;
    Ok((c.width, c.height, c.data))
}

/// The extrinsics in librealsense's `.db3` string form,
/// `rotation=r0,…,r8;translation=t0,t1,t2` (rotation column-major, translation in metres).
pub fn kv_extrinsics(text: &str) -> Result<crate::align::Extrinsics, String> {
    let numbers = |key: &str, n: usize| -> Result<Vec<f32>, String> {
        let v = kv_lookup(text, key).ok_or_else(|| format!("`{text}` has no `{key}`"))?;
        let xs: Vec<f32> = v
            .split(',')
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("`{key}={v}`: expected {n} numbers"))?;
        if xs.len() != n || !xs.iter().all(|x| x.is_finite()) {
            return Err(format!("`{key}={v}`: expected {n} finite numbers"));
        }
        Ok(xs)
    };
    let r = numbers("rotation", 9)?;
    let t = numbers("translation", 3)?;
    let mut rotation = [0f32; 9];
    rotation.copy_from_slice(&r);
    Ok(crate::align::Extrinsics {
        rotation,
        translation: [t[0], t[1], t[2]],
    })
}

/// Size of the `compressed_depth_image_transport` config header (an `int32` format and two
/// `float` depth-quantisation parameters) in front of the PNG.
const COMPRESSED_DEPTH_HEADER_BYTES: usize = 12;

/// Depth values `(width, height, data)` of a `compressedDepth png` `CompressedImage` (what
/// librealsense ≥ 2.57 writes to `.db3`): a 12-byte config header, then a 16-bit grayscale PNG
/// holding the raw values.
pub fn compressed_depth(img: &CompressedImage<'_>) -> Result<(u32, u32, Vec<u16>), PixelError> {
    let format = img.format.to_ascii_lowercase();
    let (pixel_format, codec) = format.split_once(';').unwrap_or(("", format.as_str()));
    let codec = codec.trim();
    if !is_depth16(pixel_format.trim()) {
        return Err(PixelError::Encoding(img.format.clone()));
    }
    if codec != "compresseddepth png" && codec != "png" {
        return Err(PixelError::Compressed(format!(
            "unsupported compressed format `{}` (expected `16UC1; compressedDepth png`)",
            img.format
        )));
    }
    let png_bytes = if img.data.starts_with(PNG_SIGNATURE) {
        img.data
    } else {
        img.data
            .get(COMPRESSED_DEPTH_HEADER_BYTES..)
            .filter(|b| b.starts_with(PNG_SIGNATURE))
            .ok_or_else(|| {
                PixelError::Compressed(
                    "compressedDepth payload does not hold a PNG after its 12-byte header".into(),
                )
            })?
    };
    decode_png16(png_bytes)
}

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Decodes a 16-bit grayscale PNG into `(width, height, values)`.
pub fn decode_png16(bytes: &[u8]) -> Result<(u32, u32, Vec<u16>), PixelError> {
    let bad = |e: png::DecodingError| PixelError::Compressed(format!("PNG: {e}"));
    // The same allocation cap as the depth-file decoder (the image buffer, then the values).
    let limit = exograsp_io::DECODE_LIMIT_BYTES;
    let mut decoder =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: limit });
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(bad)?;
    let info = reader.info();
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(PixelError::Compressed(format!(
            "PNG is {:?} {}-bit (expected 16-bit grayscale)",
            info.color_type, info.bit_depth as u8
        )));
    }
    let (width, height) = (info.width, info.height);
    let needed = u64::from(width) * u64::from(height) * 2;
    // A PNG header can claim any size; refuse what no depth camera makes before allocating.
    if needed > limit as u64 {
        return Err(PixelError::Compressed(format!(
            "PNG claims {width}x{height} pixels ({needed} bytes), more than the {limit}-byte limit \
             (larger than any depth stream)"
        )));
    }
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(bad)?;
    // Read on to IEND, as the depth-file decoder does: a truncated PNG is refused.
    reader.finish().map_err(bad)?;
    let bytes = &buf[..frame.buffer_size()];
    Ok((
        width,
        height,
        bytes
            .chunks_exact(2)
            .map(|p| u16::from_be_bytes([p[0], p[1]]))
            .collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG of a 16-bit grayscale IHDR claiming `width` × `height`, with no image data.
    fn png_header_only(width: u32, height: u32) -> Vec<u8> {
        fn crc32(bytes: &[u8]) -> u32 {
            let mut c = !0u32;
            for &b in bytes {
                c ^= u32::from(b);
                for _ in 0..8 {
                    c = if c & 1 == 1 {
                        0xEDB8_8320 ^ (c >> 1)
                    } else {
                        c >> 1
                    };
                }
            }
            !c
        }
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&width.to_be_bytes());
        ihdr.extend_from_slice(&height.to_be_bytes());
        ihdr.extend_from_slice(&[16, 0, 0, 0, 0]);
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        png.extend_from_slice(&13u32.to_be_bytes());
        png.extend_from_slice(&ihdr);
        png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
        // An empty IDAT, so that the header is read in full.
        png.extend_from_slice(&0u32.to_be_bytes());
        png.extend_from_slice(b"IDAT");
        png.extend_from_slice(&crc32(b"IDAT").to_be_bytes());
        png
    }

    #[test]
    fn png16_refuses_sizes_past_the_decode_limit_before_allocating() {
        // 16384 × 16384 × 2 bytes = 512 MiB > 256 MiB.
        let err = decode_png16(&png_header_only(16384, 16384)).unwrap_err();
        assert!(err.to_string().contains("limit"), "{err}");
    }

    #[test]
    fn png16_refuses_a_png_cut_before_iend() {
        let mut enc = Vec::new();
        {
            let mut w = png::Encoder::new(&mut enc, 4, 3);
            w.set_color(png::ColorType::Grayscale);
            w.set_depth(png::BitDepth::Sixteen);
            let mut w = w.write_header().unwrap();
            w.write_image_data(&[7u8; 24]).unwrap();
        }
        let (w, h, v) = decode_png16(&enc).unwrap();
        assert_eq!((w, h, v.len()), (4, 3, 12));
        // Without its 12-byte IEND chunk.
        assert!(decode_png16(&enc[..enc.len() - 12]).is_err());
    }

    #[test]
    fn f32_values_keep_their_decimal_meaning() {
        assert_eq!(f32_as_decimal(0.001), 0.001);
        assert_eq!(f32_as_decimal(612.937), 612.937);
        assert_eq!(f64_maybe_f32(f64::from(322.549f32)), 322.549);
        assert_eq!(f64_maybe_f32(0.1), 0.1);
    }

    #[test]
    fn kv_strings() {
        let s = "width=640;height=480;fx=612.937012;model=Brown Conrady;";
        assert_eq!(kv_lookup(s, "fx"), Some("612.937012"));
        assert_eq!(kv_lookup(s, "model"), Some("Brown Conrady"));
        assert_eq!(kv_lookup(s, "fy"), None);
    }

    #[test]
    fn colour_images_in_every_channel_order() {
        let data = [1, 2, 3, 4, 5, 6, 0xEE, 7, 8, 9, 10, 11, 12, 0xEE];
        let mut img = Image {
            header: Header {
                seq: None,
                stamp_s: 0.0,
            },
            height: 2,
            width: 2,
            encoding: "rgb8".into(),
            is_bigendian: false,
            step: 7,
            data: &data,
        };
        assert_eq!(
            image_rgb(&img).unwrap(),
            vec![1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
        );
        img.encoding = "BGR8".into();
        assert_eq!(image_rgb(&img).unwrap()[..3], [3, 2, 1]);
        img.encoding = "mono8".into();
        assert!(matches!(image_rgb(&img), Err(PixelError::ColorEncoding(_))));
        img.encoding = "rgba8".into();
        assert!(matches!(image_rgb(&img), Err(PixelError::Size { .. })));
        let e = kv_extrinsics("rotation=1,0,0,0,1,0,0,0,1;translation=0.015,0,0").unwrap();
        assert_eq!(e.translation, [0.015, 0.0, 0.0]);
        assert!(kv_extrinsics("rotation=1,0,0;translation=0,0,0").is_err());
    }

    #[test]
    fn raw_image_respects_step_and_byte_order() {
        let data = [1, 0, 2, 0, 0xEE, 3, 0, 4, 0, 0xEE];
        let mut img = Image {
            header: Header {
                seq: None,
                stamp_s: 0.0,
            },
            height: 2,
            width: 2,
            encoding: "mono16".into(),
            is_bigendian: false,
            step: 5,
            data: &data,
        };
        assert_eq!(image_depth(&img).unwrap(), vec![1, 2, 3, 4]);
        img.is_bigendian = true;
        assert_eq!(image_depth(&img).unwrap(), vec![256, 512, 768, 1024]);
        img.step = 3;
        assert!(image_depth(&img).is_err());
        img.step = 5;
        img.encoding = "rgb8".into();
        assert!(matches!(image_depth(&img), Err(PixelError::Encoding(_))));
    }
}
