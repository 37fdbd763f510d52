//! The camera node's own frame message (`<prefix>/camera/depth`): frame number, timestamp,
//! intrinsics Φ (eq. 2), depth unit and the depth values, losslessly compressed.
//!
//! Codecs (`--codec`), all lossless on 16-bit depth:
//!
//! - `rvl`: run-length of zero (invalid) pixels and zig-zag deltas of the others in 3-bit
//!   variable-length nibbles (Wilson, "Fast lossless depth image compression", ISS 2017);
//! - `png`: 16-bit grey PNG (the frame folders' format, `exograsp_io::depth::encode_png_depth`);
//! - `raw`: the values, little endian (for shared memory, where copying is the only cost).
//!
//! Bytes and CPU per frame of each are measured by `exograsp node codecs` (docs/ros2.md).
//!
//! Layout (little endian): `b"EXGD"`, version `u8` = 1, codec `u8`, width `u32`, height `u32`,
//! depth unit `f64` m, fx fy cx cy `f64` px, frame number `u64`, timestamp `f64` s, the
//! camera's nominal rate `f64` fps (0: unknown), payload length `u32`, payload.

use std::str::FromStr;

use exograsp_core::{DepthImage, Intrinsics};
use exograsp_io::source::Frame;

/// A depth codec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// Values as they are.
    Raw,
    /// Run-length / variable-length deltas.
    Rvl,
    /// 16-bit grey PNG.
    Png,
}

impl Codec {
    /// All codecs.
    pub const ALL: [Codec; 3] = [Codec::Raw, Codec::Rvl, Codec::Png];

    fn id(self) -> u8 {
        match self {
            Codec::Raw => 0,
            Codec::Rvl => 1,
            Codec::Png => 2,
        }
    }

    fn from_id(id: u8) -> Option<Codec> {
        Codec::ALL.into_iter().find(|c| c.id() == id)
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Codec::Raw => "raw",
            Codec::Rvl => "rvl",
            Codec::Png => "png",
        }
    }

    /// Compresses `width × height` depth values.
    pub fn encode(self, width: u32, height: u32, data: &[u16]) -> Result<Vec<u8>, CodecError> {
        match self {
            Codec::Raw => Ok(data.iter().flat_map(|v| v.to_le_bytes()).collect()),
            Codec::Rvl => Ok(rvl_encode(data)),
            Codec::Png => {
                let img = DepthImage::new(width, height, 0.001, data.to_vec())
                    .map_err(|e| CodecError(format!("png: {e}")))?;
                exograsp_io::depth::encode_png_depth(&img)
                    .map_err(|e| CodecError(format!("png: {e}")))
            }
        }
    }

    /// Decompresses exactly `n` values.
    pub fn decode(self, payload: &[u8], n: usize) -> Result<Vec<u16>, CodecError> {
        match self {
            Codec::Raw => {
                if payload.len() != 2 * n {
                    return Err(CodecError(format!(
                        "raw: expected {} bytes for {n} values, got {}",
                        2 * n,
                        payload.len()
                    )));
                }
                Ok(payload
                    .chunks_exact(2)
                    .map(|c| u16::from_le_bytes([c[0], c[1]]))
                    .collect())
            }
            Codec::Rvl => rvl_decode(payload, n),
            Codec::Png => {
                let d = exograsp_io::depth::decode_png_depth(payload)
                    .map_err(|e| CodecError(format!("png: {e}")))?;
                if d.data.len() != n {
                    return Err(CodecError(format!(
                        "png: expected {n} values, the image has {}",
                        d.data.len()
                    )));
                }
                Ok(d.data)
            }
        }
    }
}

impl FromStr for Codec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Codec::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| format!("--codec: expected rvl, png or raw, got `{s}`"))
    }
}

/// A message that cannot be decoded; the text says which part and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct CodecError(pub String);

/// Nibble writer: 4-bit units, high nibble first.
struct Nibbles {
    out: Vec<u8>,
    half: bool,
}

impl Nibbles {
    fn push(&mut self, nib: u8) {
        if self.half {
            *self.out.last_mut().expect("a half-filled byte") |= nib;
        } else {
            self.out.push(nib << 4);
        }
        self.half = !self.half;
    }

    /// A value in 3-bit groups, low first; the high bit of each nibble says "more follow".
    fn vle(&mut self, mut v: u32) {
        loop {
            let mut nib = (v & 7) as u8;
            v >>= 3;
            if v != 0 {
                nib |= 8;
            }
            self.push(nib);
            if v == 0 {
                return;
            }
        }
    }
}

/// RVL encoding of `data`: alternating (zeros run, non-zero run) lengths, each non-zero value as
/// the zig-zag of its difference to the previous non-zero value.
pub fn rvl_encode(data: &[u16]) -> Vec<u8> {
    let mut w = Nibbles {
        out: Vec::with_capacity(data.len() / 2),
        half: false,
    };
    let mut prev: i32 = 0;
    let mut i = 0;
    while i < data.len() {
        let zeros = data[i..].iter().take_while(|&&v| v == 0).count();
        w.vle(zeros as u32);
        i += zeros;
        let nonzeros = data[i..].iter().take_while(|&&v| v != 0).count();
        w.vle(nonzeros as u32);
        for &v in &data[i..i + nonzeros] {
            let delta = i32::from(v) - prev;
            let zigzag = ((delta << 1) ^ (delta >> 31)) as u32;
            w.vle(zigzag);
            prev = i32::from(v);
        }
        i += nonzeros;
    }
    w.out
}

struct NibbleReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl NibbleReader<'_> {
    fn next(&mut self) -> Result<u8, CodecError> {
        let byte = self
            .buf
            .get(self.pos / 2)
            .ok_or_else(|| CodecError("rvl: the payload ends early".into()))?;
        let nib = if self.pos % 2 == 0 {
            byte >> 4
        } else {
            byte & 15
        };
        self.pos += 1;
        Ok(nib)
    }

    fn vle(&mut self) -> Result<u32, CodecError> {
        let mut v: u32 = 0;
        for shift in (0..33).step_by(3) {
            let nib = self.next()?;
            v |= u32::from(nib & 7)
                .checked_shl(shift)
                .filter(|_| shift < 32)
                .ok_or_else(|| CodecError("rvl: a value longer than 32 bits".into()))?;
            if nib & 8 == 0 {
                return Ok(v);
            }
        }
        Err(CodecError("rvl: a value longer than 32 bits".into()))
    }
}

/// Decodes exactly `n` values from an RVL payload.
pub fn rvl_decode(payload: &[u8], n: usize) -> Result<Vec<u16>, CodecError> {
    let mut r = NibbleReader {
        buf: payload,
        pos: 0,
    };
    let mut out = Vec::with_capacity(n);
    let mut prev: i32 = 0;
    while out.len() < n {
        let zeros = r.vle()? as usize;
        if zeros > n - out.len() {
            return Err(CodecError(format!(
                "rvl: a run of {zeros} zeros past the image's {n} values"
            )));
        }
        out.resize(out.len() + zeros, 0);
        let nonzeros = r.vle()? as usize;
        if nonzeros > n - out.len() {
            return Err(CodecError(format!(
                "rvl: a run of {nonzeros} values past the image's {n} values"
            )));
        }
        for _ in 0..nonzeros {
            let z = r.vle()?;
            let delta = ((z >> 1) as i32) ^ -((z & 1) as i32);
            let v = prev + delta;
            if !(1..=i32::from(u16::MAX)).contains(&v) {
                return Err(CodecError(format!(
                    "rvl: a decoded value {v} outside 1..=65535"
                )));
            }
            out.push(v as u16);
            prev = v;
        }
    }
    // Padding: at most the last byte's low nibble.
    if r.pos.div_ceil(2) != payload.len() {
        return Err(CodecError(format!(
            "rvl: {} bytes after the image's {n} values",
            payload.len() - r.pos.div_ceil(2)
        )));
    }
    Ok(out)
}

const MAGIC: &[u8; 4] = b"EXGD";

/// The message a camera node puts after its source's last frame: `b"EXGE"` and the number of
/// frames published (`u64`), so that hosts end the stream as a local source ends.
pub fn encode_end(frames: u64) -> Vec<u8> {
    let mut b = b"EXGE".to_vec();
    b.extend_from_slice(&frames.to_le_bytes());
    b
}

/// The frame count of an end-of-stream message, `None` for any other message.
pub fn decode_end(b: &[u8]) -> Option<u64> {
    (b.len() == 12 && &b[..4] == b"EXGE").then(|| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[4..]);
        u64::from_le_bytes(a)
    })
}
const VERSION: u8 = 1;
const HEADER_LEN: usize = 4 + 1 + 1 + 4 + 4 + 8 * 5 + 8 + 8 + 8 + 4;

/// Encodes a frame with `codec` into the camera node's message; `nominal_fps` is the source's
/// rate (0 if it has none).
pub fn encode_frame(frame: &Frame, codec: Codec, nominal_fps: f64) -> Result<Vec<u8>, CodecError> {
    let d = &frame.depth;
    let payload = codec.encode(d.width, d.height, &d.data)?;
    let mut b = Vec::with_capacity(HEADER_LEN + payload.len());
    b.extend_from_slice(MAGIC);
    b.push(VERSION);
    b.push(codec.id());
    b.extend_from_slice(&d.width.to_le_bytes());
    b.extend_from_slice(&d.height.to_le_bytes());
    let i = &frame.intrinsics;
    for v in [d.depth_unit_m, i.fx, i.fy, i.cx, i.cy] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&frame.frame_number.to_le_bytes());
    b.extend_from_slice(&frame.timestamp_s.to_le_bytes());
    b.extend_from_slice(&nominal_fps.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    b.extend_from_slice(&payload);
    Ok(b)
}

/// Largest image the decoder accepts, pixels (a broken header must not allocate gigabytes).
pub const MAX_PIXELS: u64 = 4096 * 4096;

/// A decoded camera node message.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedFrame {
    /// The frame.
    pub frame: Frame,
    /// Its codec.
    pub codec: Codec,
    /// The camera's nominal rate, fps (0: unknown).
    pub nominal_fps: f64,
}

/// Decodes a camera node message into a frame; `origin` names the stream in the frame.
pub fn decode_frame(b: &[u8], origin: &str) -> Result<DecodedFrame, CodecError> {
    let bad = |m: String| CodecError(format!("frame message: {m}"));
    if b.len() < HEADER_LEN {
        return Err(bad(format!(
            "expected at least {HEADER_LEN} bytes of header, got {}",
            b.len()
        )));
    }
    if &b[..4] != MAGIC {
        return Err(bad(format!(
            "expected the magic `EXGD`, got {:02x?}",
            &b[..4]
        )));
    }
    if b[4] != VERSION {
        return Err(bad(format!("expected version {VERSION}, got {}", b[4])));
    }
    let codec = Codec::from_id(b[5]).ok_or_else(|| bad(format!("unknown codec id {}", b[5])))?;
    let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u64_at = |o: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[o..o + 8]);
        u64::from_le_bytes(a)
    };
    let f64_at = |o: usize| f64::from_bits(u64_at(o));
    let (width, height) = (u32_at(6), u32_at(10));
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(bad(format!(
            "{width}x{height}: larger than {MAX_PIXELS} pixels"
        )));
    }
    let unit = f64_at(14);
    let intrinsics = Intrinsics {
        width,
        height,
        fx: f64_at(22),
        fy: f64_at(30),
        cx: f64_at(38),
        cy: f64_at(46),
    };
    intrinsics
        .validate()
        .map_err(|e| bad(format!("intrinsics: {e}")))?;
    let frame_number = u64_at(54);
    let timestamp_s = f64_at(62);
    let nominal_fps = f64_at(70);
    if !(nominal_fps.is_finite() && nominal_fps >= 0.0) {
        return Err(bad(format!(
            "nominal rate: expected fps >= 0, got {nominal_fps}"
        )));
    }
    if !timestamp_s.is_finite() {
        return Err(bad(format!(
            "timestamp: expected a finite time, got {timestamp_s}"
        )));
    }
    let len = u32_at(78) as usize;
    let payload = &b[HEADER_LEN..];
    if payload.len() != len {
        return Err(bad(format!(
            "the header says {len} payload bytes, the message has {}",
            payload.len()
        )));
    }
    let data = codec.decode(payload, width as usize * height as usize)?;
    let depth = DepthImage::new(width, height, unit, data).map_err(|e| bad(e.to_string()))?;
    Ok(DecodedFrame {
        frame: Frame {
            depth,
            intrinsics,
            color: None,
            frame_number,
            timestamp_s,
            origin: format!("{origin}#{frame_number}"),
        },
        codec,
        nominal_fps,
    })
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn frame(w: u32, h: u32, data: Vec<u16>) -> Frame {
        Frame {
            depth: DepthImage::new(w, h, 0.001, data).unwrap(),
            intrinsics: Intrinsics {
                width: w,
                height: h,
                fx: 600.0,
                fy: 601.0,
                cx: w as f64 / 2.0,
                cy: h as f64 / 2.0,
            },
            color: None,
            frame_number: 42,
            timestamp_s: 1.25,
            origin: "test".into(),
        }
    }

    #[test]
    fn rvl_codes_runs_and_deltas() {
        // 2 zeros, 2 values (1000, 1001): vle(2) vle(2) zigzag(1000)=2000 vle, zigzag(1)=2.
        let e = rvl_encode(&[0, 0, 1000, 1001]);
        assert_eq!(rvl_decode(&e, 4).unwrap(), vec![0, 0, 1000, 1001]);
        assert_eq!(rvl_encode(&[]), Vec::<u8>::new());
        assert!(rvl_decode(&e, 3).is_err());
        assert!(rvl_decode(&e, 5).is_err());
        assert!(rvl_decode(&e[..e.len() - 1], 4).is_err());
    }

    #[test]
    fn the_end_of_stream_is_no_frame() {
        assert_eq!(decode_end(&encode_end(9)), Some(9));
        assert!(decode_frame(&encode_end(9), "x").is_err());
        let f = frame(1, 1, vec![5]);
        assert_eq!(
            decode_end(&encode_frame(&f, Codec::Raw, 0.0).unwrap()),
            None
        );
    }

    #[test]
    fn frames_carry_their_metadata() {
        let f = frame(3, 2, vec![0, 500, 501, 0, 0, 65535]);
        for codec in Codec::ALL {
            let b = encode_frame(&f, codec, 30.0).unwrap();
            let d = decode_frame(&b, "zenoh:x").unwrap();
            assert_eq!((d.codec, d.nominal_fps), (codec, 30.0));
            let g = d.frame;
            assert_eq!(
                (g.depth.clone(), g.intrinsics, g.frame_number, g.timestamp_s),
                (f.depth.clone(), f.intrinsics, 42, 1.25)
            );
            assert_eq!(g.origin, "zenoh:x#42");
        }
    }

    #[test]
    fn broken_messages_say_what_is_wrong() {
        let f = frame(2, 2, vec![1, 2, 3, 4]);
        let b = encode_frame(&f, Codec::Rvl, 0.0).unwrap();
        let msg = |b: &[u8]| decode_frame(b, "x").unwrap_err().to_string();
        assert!(msg(&b[..10]).contains("at least"));
        let mut m = b.clone();
        m[0] = b'X';
        assert!(msg(&m).contains("magic"));
        let mut m = b.clone();
        m[5] = 9;
        assert!(msg(&m).contains("unknown codec id 9"));
        let mut m = b.clone();
        m.push(0);
        assert!(msg(&m).contains("payload bytes"));
        let mut m = b.clone();
        m[22..30].copy_from_slice(&(-1.0f64).to_le_bytes());
        assert!(msg(&m).contains("intrinsics"));
        let mut m = b.clone();
        m[6..10].copy_from_slice(&100_000u32.to_le_bytes());
        m[10..14].copy_from_slice(&100_000u32.to_le_bytes());
        assert!(msg(&m).contains("larger than"));
    }

    proptest! {
        #[test]
        fn every_codec_is_lossless(w in 1u32..24, h in 1u32..24, seed in any::<u64>(), zero_every in 1u64..6) {
            let n = (w * h) as u64;
            let data: Vec<u16> = (0..n).map(|i| {
                let x = seed.wrapping_mul(i + 1).rotate_left(17);
                if x % zero_every == 0 { 0 } else { (x >> 20) as u16 }
            }).collect();
            for codec in Codec::ALL {
                let e = codec.encode(w, h, &data).unwrap();
                prop_assert_eq!(&codec.decode(&e, data.len()).unwrap(), &data);
            }
        }

        #[test]
        fn no_payload_panics_rvl(bytes in proptest::collection::vec(any::<u8>(), 0..64), n in 0usize..64) {
            let _ = rvl_decode(&bytes, n);
        }
    }
}
